"""Task-space tracking (metrics.frame): the frame's position by forward kinematics against numpy's
closed form of the rail-mounted SCARA, the summary's task_rms/task_max, the checks."""

from pathlib import Path

import numpy as np
import pytest

from extras import require
from fosmc.build import build_scenario
from fosmc.config import load_config
from fosmc.errors import ConfigError
from fosmc.metrics import summary
from fosmc.result import Result
from fosmc.simulate import simulate

SCARA = Path(__file__).resolve().parents[1] / "examples" / "scara-faults" / "scara.urdf"
RUN = {"plant.kind": "pinocchio", "plant.model": str(SCARA), "initial.q0": [0.1, 0.3, -0.6],
       "initial.dq0": [0.0, 0.0, 0.0], "controller.kind": "ctc", "disturbance.kind": "none",
       "reference.kind": "sinusoid", "reference.offset": [0.0, 0.4, -0.5], "reference.amplitude": [0.2, 0.5, 0.4],
       "reference.frequency": [0.5, 0.4, 0.7], "reference.phase": [0.0, 0.0, 0.0], "sim.t_final": 1.0,
       "metrics.frame": "tool", "metrics.transient": 0.5}


def scara_tool(q):
    """The tool frame of scara.urdf: the carriage at x = q_rail, the shoulder 0.2 m above it,
    links of 0.35 m and 0.30 m turning about z."""
    x, a, b = q[:, 0], q[:, 1], q[:, 2]
    return np.stack([x + 0.35 * np.cos(a) + 0.30 * np.cos(a + b), 0.35 * np.sin(a) + 0.30 * np.sin(a + b),
                     np.full_like(x, 0.2)], axis=1)


@pytest.mark.parametrize("dynamics", ["compiled", "engine"])
def test_the_frame_is_numpy_forward_kinematics(dynamics, tmp_path):
    require("pinocchio")
    r = simulate(build_scenario(load_config("paper", {**RUN, "plant.dynamics": dynamics})))
    np.testing.assert_allclose(r.frame_position, scara_tool(r.q), rtol=0, atol=1e-14)
    np.testing.assert_allclose(r.frame_reference, scara_tool(r.qd), rtol=0, atol=1e-14)
    s = summary(r, transient=0.5)
    d = np.linalg.norm(scara_tool(r.q) - scara_tool(r.qd), axis=1)[r.t >= 0.5]
    assert s["task_rms"] == pytest.approx(np.sqrt(np.mean(d ** 2)), rel=1e-12)
    assert s["task_max"] == pytest.approx(d.max(), rel=1e-12)
    back = Result.load(r.save(tmp_path / "run"))
    np.testing.assert_array_equal(back.frame_position, r.frame_position)
    from fosmc.plots import save_figures, standard_plots

    (png,) = save_figures({"task_error": standard_plots(r)["task_error"]}, tmp_path)
    assert Path(png).stat().st_size > 10_000


def test_a_joint_frame():
    require("pinocchio")
    r = simulate(build_scenario(load_config("paper", {**RUN, "metrics.frame": "elbow"})))
    q = r.q
    np.testing.assert_allclose(r.frame_position, np.stack([q[:, 0] + 0.35 * np.cos(q[:, 1]), 0.35 * np.sin(q[:, 1]),
                                                            np.full(q.shape[0], 0.2)], axis=1), rtol=0, atol=1e-14)


def test_an_mjcf_body_is_where_the_same_urdf_link_is():
    require("pinocchio")
    require("mujoco")
    arm3 = Path(__file__).resolve().parents[1] / "examples" / "arm3"
    base = str(arm3 / "config.toml")
    q = np.random.default_rng(0).uniform(-1, 1, size=(20, 3))
    urdf = build_scenario(load_config(base, {"plant.kind": "pinocchio", "plant.model": str(arm3 / "arm3.urdf")}))
    mjcf = build_scenario(load_config(base))
    np.testing.assert_allclose(mjcf.true_model.frame_positions("forearm", q),
                               urdf.true_model.frame_positions("forearm", q), rtol=0, atol=1e-12)


@pytest.mark.parametrize(("overrides", "match"), [
    ({"metrics.frame": "hand"}, r"metrics.frame = 'hand': .*no such frame; its links: .*tool"),
])
def test_a_bad_frame_is_refused_before_the_run(overrides, match):
    require("pinocchio")
    with pytest.raises(ConfigError, match=match):
        build_scenario(load_config("paper", {**RUN, **overrides}))


def test_the_two_link_arm_has_no_named_frames():
    with pytest.raises(ConfigError, match=r"metrics.frame = 'tip'.*needs a URDF"):
        build_scenario(load_config("paper", {"metrics.frame": "tip", "sim.t_final": 0.1}))
