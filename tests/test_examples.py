"""The shipped robots and their configs, end to end, and `fosmc model inspect`."""

import importlib.util
import json
import sys

import numpy as np
import pytest
from click.testing import CliRunner

from extras import EXAMPLES, require
from fosmc.cli import main
from fosmc.config import load_config
from fosmc.build import run
from fosmc.errors import ConfigError
from fosmc.result import Result

ROBOTS = {"paper-arm": "arm", "arm3": "arm3", "arm6": "arm6"}


def test_committed_model_files_are_what_the_generator_writes():
    spec = importlib.util.spec_from_file_location("make_models", EXAMPLES / "make_models.py")
    gen = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = gen  # dataclasses look their module up while the class is built
    try:
        spec.loader.exec_module(gen)
    finally:
        del sys.modules[spec.name]
    for folder, (stem, table, gravity) in gen.ROBOTS.items():
        assert (EXAMPLES / folder / f"{stem}.urdf").read_text() == gen.urdf(stem, table())
        assert (EXAMPLES / folder / f"{stem}.xml").read_text() == gen.mjcf(stem, table(), gravity)


@pytest.mark.parametrize("folder", ROBOTS)
def test_every_example_has_a_valid_config_with_absolute_model_paths(folder):
    cfg = load_config(EXAMPLES / folder / "config.toml")
    assert cfg.plant.kind == "mujoco" and cfg.controller.kind == "afoifxtsm"
    assert cfg.plant.model == str((EXAMPLES / folder / f"{ROBOTS[folder]}.xml").resolve())


@pytest.mark.parametrize("folder", ["arm3", "arm6"])
@pytest.mark.parametrize("kind", ["mujoco", "pinocchio"])
def test_fosmc_run_on_each_example_and_plant(tmp_path, folder, kind):
    require(kind)
    stem = ROBOTS[folder]
    sets = ["--set", "sim.t_final=0.4"]
    if kind == "pinocchio":
        sets += ["--set", "plant.kind=pinocchio", "--set", f"plant.model={EXAMPLES / folder / stem}.urdf"]
    out = tmp_path / "run"
    res = CliRunner().invoke(main, ["run", str(EXAMPLES / folder / "config.toml"), *sets, "--out", str(out)])
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    n = 3 if folder == "arm3" else 6
    assert len(summary["e_rms"]) == n and all(np.isfinite(summary["e_rms"]))
    assert (out / "errors.png").stat().st_size > 10_000 and (out / f"torque_{n}.png").exists()
    r = Result.load(out)
    assert list(r.info.joint_names) == [f"joint{i + 1}" for i in range(n)]
    assert np.abs(r.e1[-1]).max() < np.abs(r.e1[0]).max()  # tracking error shrinks


def test_mujoco_and_pinocchio_plants_agree_on_the_6dof_example():
    """Same robot, same uncertainty (no Coulomb: MuJoCo models it as a constraint), two engines."""
    require("mujoco"), require("pinocchio")
    from fosmc.build import run

    base = {"sim.t_final": 0.5, "uncertainty.coulomb": 0.0, "disturbance.hold": "step"}
    mj = load_config(EXAMPLES / "arm6" / "config.toml", base)
    pn = load_config(EXAMPLES / "arm6" / "config.toml",
                     {**base, "plant.kind": "pinocchio", "plant.model": str(EXAMPLES / "arm6" / "arm6.urdf"),
                      "plant.nominal_model": str(EXAMPLES / "arm6" / "arm6.xml")})
    a, b = run(mj), run(pn)
    assert np.abs(a.e1 - b.e1).max() < 1e-8


def test_file_plants_need_a_model_path():
    with pytest.raises(ConfigError, match="plant.model is required for plant.kind = 'mujoco'"):
        load_config("paper", {"plant.kind": "mujoco"})
    with pytest.raises(ConfigError, match="plant.kind"):
        load_config("paper", {"plant.kind": "bullet"})


def test_shapes_of_an_n_joint_config_are_checked():
    require("mujoco")
    from fosmc.build import run

    with pytest.raises(ConfigError, match=r"initial.q0 = \[0.0, 0.0\]: the model has 6 joints, so initial.q0 needs 6"):
        run(load_config(EXAMPLES / "arm6" / "config.toml", {"initial.q0": [0.0, 0.0], "sim.t_final": 0.01}))
    with pytest.raises(ConfigError, match="reference.offset must be a list of 6"):
        run(load_config(EXAMPLES / "arm6" / "config.toml", {"reference.offset": [0.0], "sim.t_final": 0.01}))
    with pytest.raises(ConfigError, match="disturbance.kind = 'paper' is defined for 2 joints"):
        run(load_config(EXAMPLES / "arm6" / "config.toml", {"disturbance.kind": "paper", "sim.t_final": 0.01}))


@pytest.mark.parametrize(("path", "backend"), [("arm6/arm6.urdf", "pinocchio"), ("arm6/arm6.xml", "mujoco")])
def test_model_inspect_json(path, backend):
    require(backend)
    q = "0.1,0.2,0.3,0.4,0.5,0.6"
    res = CliRunner().invoke(main, ["model", "inspect", str(EXAMPLES / path), "--q", q, "--dq", "1 0 0 0 0 -1", "--json"])
    assert res.exit_code == 0, res.output
    info = json.loads(res.output)
    assert info["backend"] == backend and info["n_joints"] == 6 and len(info["joint_names"]) == 6
    M, C, G, b = (np.array(info[k]) for k in ("M", "C", "G", "bias"))
    dq = np.array([1.0, 0, 0, 0, 0, -1.0])
    assert M.shape == (6, 6) and np.allclose(M, M.T) and np.all(np.linalg.eigvalsh(M) > 0)
    np.testing.assert_allclose(C @ dq + G, b, atol=1e-12)
    text = CliRunner().invoke(main, ["model", "inspect", str(EXAMPLES / path)])
    assert "joints (6):\n  joint1           revolute   position [" in text.output and "M =" in text.output


def test_model_inspect_reports_wrong_lengths():
    require("pinocchio")
    res = CliRunner().invoke(main, ["model", "inspect", str(EXAMPLES / "arm3" / "arm3.urdf"), "--q", "1,2"])
    assert res.exit_code == 2 and "--q needs 3 values" in res.output


def test_the_config_in_the_own_robot_guide_runs(tmp_path):
    require("mujoco")
    from fosmc.build import run

    text = (EXAMPLES.parent / "docs" / "own-robot.md").read_text()
    block = text.split("```toml\n", 1)[1].split("```", 1)[0]
    (tmp_path / "my_robot.xml").write_text((EXAMPLES / "arm3" / "arm3.xml").read_text())
    (tmp_path / "config.toml").write_text(block)
    result = run(load_config(tmp_path / "config.toml", {"sim.t_final": 0.2}))
    assert result.q.shape == (2001, 3) and result.info.status == "ok"


def test_the_pick_and_place_example_end_to_end(tmp_path):
    """examples/pick-and-place: the committed CSV is what make_trajectory.py writes; the config runs
    the 6-DOF arm on it; the run exported as .mat loads back with scipy in plot_mat.py, equal to
    result.npz, and plots."""
    require("pinocchio")
    folder = EXAMPLES / "pick-and-place"

    def module(name):
        spec = importlib.util.spec_from_file_location(name, folder / f"{name}.py")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return mod

    gen = module("make_trajectory")
    assert gen.write(tmp_path / "again.csv").read_text() == (folder / "pick_place.csv").read_text()
    t, q, dq = gen.trajectory()
    assert np.all(np.abs(dq) <= np.array(gen.MAX_VELOCITY) * (1 + 1e-6))  # within the limits it was timed by
    out = tmp_path / "run"
    res = CliRunner().invoke(main, ["run", str(folder / "config.toml"), "--set", "sim.t_final=1.5", "--out", str(out)])
    assert res.exit_code == 0, res.output
    r = Result.load(out)
    np.testing.assert_allclose(r.qd[r.t <= t[-1]][::100], q[: int(1.5 * 100) + 1], atol=1e-9)  # the recording, at its samples
    assert np.abs(r.e1).max() < 1e-2
    res = CliRunner().invoke(main, ["export", "data", str(out), "--format", "mat", "--out", str(tmp_path / "pp.mat")])
    assert res.exit_code == 0, res.output
    plot = module("plot_mat")
    back = plot.load(tmp_path / "pp.mat")
    np.testing.assert_array_equal(back["q"], r.q)
    np.testing.assert_array_equal(back["tau"], r.tau)
    assert back["joint_names"] == list(r.info.joint_names)
    assert plot.plot(back, tmp_path / "pp.png").stat().st_size > 20_000


def _scara_module():
    spec = importlib.util.spec_from_file_location("scara_run", EXAMPLES / "scara-faults" / "run.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_scara_faults_example_end_to_end(tmp_path):
    """examples/scara-faults: one command writes the table, the figure and the alarm times; the
    faults show where they should (no alarm while healthy, the shoulder's alarm after 3 s, the
    elbow's after its lock at 4 s, the locked elbow still)."""
    require("pinocchio")
    scara = _scara_module()
    assert scara.main(["--out", str(tmp_path), "--t-final", "4.5", "--no-run-plots"]) == 0
    alarms = json.loads((tmp_path / "detection.json").read_text())
    for law in scara.LAWS:
        assert alarms[f"{law}-healthy"] == [None, None, None]
        assert 3.0 <= alarms[f"{law}-shoulder"][1] <= 3.1
        assert alarms[f"{law}-shoulder"][2] is None
        assert 4.0 <= alarms[f"{law}-shoulder+lock"][2] <= 4.1
        locked = Result.load(tmp_path / "runs" / f"{law}-shoulder+lock")
        assert np.max(np.abs(locked.dq[locked.t >= 4.0, 2])) <= 1e-12
    table = (tmp_path / "table.md").read_text()
    assert table.count("\n| ") == len(scara.LAWS) * len(scara.CASES)  # the rows below the header
    assert (tmp_path / "task_error.png").stat().st_size > 30_000 and (tmp_path / "table.csv").exists()


@pytest.mark.parametrize("law", ["ctc-pid", "afoifxtsm", "pismc-0.7", "pismc-1"])
def test_the_scara_example_raises_no_alarm_over_ten_healthy_seconds(law):
    """With the example's encoders and velocity noise, its thresholds hold over 10 s without a fault."""
    require("pinocchio")
    scara = _scara_module()
    result = run(scara.config(law, t_final=10.0))
    assert result.info.detection["alarm_time"] == [None, None, None]
    assert np.all(np.abs(result.residual).max(axis=0) < 0.5 * np.array(result.info.detection["threshold"]))
