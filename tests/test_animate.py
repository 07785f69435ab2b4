"""fosmc animate: frame counts of the written GIF and MP4, and the drawn end effector against
forward kinematics computed independently (closed form for the paper's arm, Pinocchio for a
URDF, MuJoCo for an MJCF)."""

import numpy as np
import pytest
from click.testing import CliRunner

from extras import EXAMPLES, require
from fosmc.animate import animate_run, frame_indices
from fosmc.build import run
from fosmc.cli import main
from fosmc.config import load_config
from fosmc.errors import ConfigError
from fosmc.outputs import write_run


def _saved_run(tmp_path, config, over):
    cfg = load_config(config, over)
    out = tmp_path / "run"
    out.mkdir()
    write_run(run(cfg), cfg, out, with_plots=False)
    return out


def _gif_frames(path):
    from PIL import Image

    with Image.open(path) as im:
        return im.n_frames


def _frames(path):
    if path.suffix == ".gif":
        return _gif_frames(path)
    return require("imageio_ffmpeg").count_frames_and_secs(str(path))[0]


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_the_paper_arm_is_drawn_where_its_closed_form_kinematics_put_it(tmp_path, suffix):
    d = _saved_run(tmp_path, "paper", {"sim.t_final": 0.5})
    res = animate_run(d, tmp_path / f"a{suffix}", every=250)
    assert res["frames"] == 21 == _frames(tmp_path / f"a{suffix}")
    from fosmc.result import Result

    q = Result.load(d).q[res["samples"]]
    l1, r2 = 1.0, 0.85
    tip = np.stack([l1 * np.cos(q[:, 0]) + 2 * r2 * np.cos(q.sum(1)), l1 * np.sin(q[:, 0]) + 2 * r2 * np.sin(q.sum(1)),
                    np.zeros(len(q))], axis=1)
    np.testing.assert_allclose(res["tip"], tip, rtol=0, atol=1e-12)


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_a_urdf_arm_is_drawn_where_pinocchio_puts_it(tmp_path, suffix):
    pin = require("pinocchio")
    urdf = EXAMPLES / "arm3" / "arm3.urdf"
    d = _saved_run(tmp_path, EXAMPLES / "arm3" / "config.toml",
                   {"sim.t_final": 0.3, "plant.kind": "pinocchio", "plant.model": str(urdf)})
    res = animate_run(d, tmp_path / f"a{suffix}", fps=20, every=100)
    assert res["frames"] == 31 == _frames(tmp_path / f"a{suffix}")
    from fosmc.result import Result

    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    leaf = model.njoints - 1
    for q, drawn in zip(Result.load(d).q[res["samples"]], res["tip"]):
        pin.forwardKinematics(model, data, q)
        want = data.oMi[leaf].translation + data.oMi[leaf].rotation @ (2 * model.inertias[leaf].lever)
        np.testing.assert_allclose(drawn, want, rtol=0, atol=1e-12)


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_an_mjcf_arm_is_drawn_where_mujoco_puts_it(tmp_path, suffix):
    mj = require("mujoco")
    xml = EXAMPLES / "arm6" / "arm6.xml"
    d = _saved_run(tmp_path, EXAMPLES / "arm6" / "config.toml", {"sim.t_final": 0.2})
    res = animate_run(d, tmp_path / f"a{suffix}", every=400)
    assert res["frames"] == 6 == _frames(tmp_path / f"a{suffix}")
    from fosmc.result import Result

    m = mj.MjModel.from_xml_path(str(xml))
    data = mj.MjData(m)
    j = m.njnt - 1
    b = int(m.jnt_bodyid[j])
    for q, drawn in zip(Result.load(d).q[res["samples"]], res["tip"]):
        data.qpos[:] = q
        mj.mj_kinematics(m, data)
        R = data.xmat[b].reshape(3, 3)
        want = data.xanchor[j] + R @ (2 * (m.body_ipos[b] - m.jnt_pos[j]))
        np.testing.assert_allclose(drawn, want, rtol=0, atol=1e-12)


def test_run_animate_writes_the_gif_with_the_plots(tmp_path):
    res = CliRunner().invoke(main, ["run", "paper", "--set", "sim.t_final=0.2", "--out", str(tmp_path / "r"),
                                    "--no-plots", "--animate"])
    assert res.exit_code == 0, res.output
    t = np.arange(2001) * 1e-4
    assert _gif_frames(tmp_path / "r" / "animation.gif") == len(frame_indices(t, 30.0, None)) == 7
    help_text = CliRunner().invoke(main, ["animate", "--help"]).output
    assert "fosmc animate runs/arm6 --out" in help_text


def test_bad_animate_input(tmp_path):
    d = _saved_run(tmp_path, "paper", {"sim.t_final": 0.05})
    with pytest.raises(ConfigError, match="written as .gif or .mp4"):
        animate_run(d, tmp_path / "a.avi")
    with pytest.raises(ConfigError, match="not a run directory"):
        animate_run(tmp_path, tmp_path / "a.gif")
    res = CliRunner().invoke(main, ["animate", str(d), "--out", str(tmp_path / "b.gif"), "--fps", "0"])
    assert res.exit_code == 2 and "--fps" in res.output
