"""Joints as vendors write them: continuous joints (the angle as the coordinate, Pinocchio's
(cos, sin) inside), locked joints (Pinocchio's reduced model, the MuJoCo equivalent through
MjSpec), the limits `model inspect` shows, and the errors for what stays unsupported."""

import json
import warnings

import numpy as np
import pytest
from click.testing import CliRunner

from extras import EXAMPLES, require, states
from fosmc.build import load_model, run
from fosmc.config import load_config
from fosmc.errors import ConfigError, ConfigWarning

ARM6C = EXAMPLES / "arm6-continuous" / "arm6c.urdf"
ARM7 = EXAMPLES / "arm7-gripper"
FINGERS = {"finger_left": 0.02, "finger_right": 0.015}


def _close(got, want):
    assert np.abs(np.asarray(got) - np.asarray(want)).max() <= 1e-12 * max(np.abs(want).max(), 1.0)


def test_continuous_joints_take_angles_and_match_pinocchio():
    pin = require("pinocchio")
    model = load_model(str(ARM6C))
    assert model.joint_types == ("continuous", "revolute", "revolute", "continuous", "continuous", "continuous")
    raw = pin.buildModelFromUrdf(str(ARM6C))
    data = raw.createData()
    assert raw.nq == 10 and raw.nv == 6
    revolute = load_model(str(EXAMPLES / "arm6" / "arm6.urdf"))
    for q, dq in states(6, count=20):
        q = q * 2.0  # angles beyond +-pi too
        config = np.concatenate([[np.cos(q[0]), np.sin(q[0])], q[1:3]] +
                                [[np.cos(a), np.sin(a)] for a in q[3:]])  # Pinocchio's layout, written out
        M = pin.crba(raw, data, config).copy()
        M = np.triu(M) + np.triu(M, 1).T
        for m in (model, model.tree()):
            _close(m.mass_matrix(q), M)
            _close(m.bias(q, dq), pin.nonLinearEffects(raw, data, config, dq))
            _close(m.gravity(q), pin.computeGeneralizedGravity(raw, data, config))
        _close(model.mass_matrix(q), revolute.mass_matrix(q))  # the same arm with revolute joints
        wrapped = np.where(np.array(model.joint_types) == "continuous", np.arctan2(np.sin(q), np.cos(q)), q)
        _close(model.angles(model.configuration(q)), wrapped)  # bounded joints keep their value
    lo, hi = model.position_limits()
    assert np.isinf(lo[[0, 3, 4, 5]]).all() and np.isfinite(lo[[1, 2]]).all() and np.all(hi[[0, 3]] == np.inf)


def test_model_inspect_takes_angles_of_continuous_joints_and_shows_limits():
    require("pinocchio")
    from fosmc.cli import main

    res = CliRunner().invoke(main, ["model", "inspect", str(ARM6C), "--q", "3.5,0.2,0.3,0.4,0.5,7", "--json"])
    assert res.exit_code == 0, res.output
    info = json.loads(res.output)
    q = np.array([3.5, 0.2, 0.3, 0.4, 0.5, 7.0])
    _close(info["M"], load_model(str(ARM6C)).mass_matrix(q))
    assert info["joint_types"][0] == "continuous" and info["position_limits"][0][0] is None
    assert info["position_limits"][1][1] == pytest.approx(6.2832) and info["velocity_limits"] == [20.0] * 6
    text = CliRunner().invoke(main, ["model", "inspect", str(ARM6C)]).output
    assert "joint1           continuous position [-, -]  velocity 20  effort 1000" in text


def test_a_closed_loop_runs_on_the_continuous_joint_example_across_pi():
    require("pinocchio")
    cfg = load_config(EXAMPLES / "arm6-continuous" / "config.toml", {"sim.t_final": 1.0})
    a = run(cfg)
    b = run(cfg.with_overrides({"plant.dynamics": "engine"}))
    assert a.info.engine == "compiled" and b.info.engine == "python"
    assert a.q[:, 0].max() > np.pi  # the base joint went past pi, as an angle, not wrapped
    for name in ("q", "dq", "tau"):
        assert np.abs(getattr(a, name) - getattr(b, name)).max() <= 1e-9 * np.abs(getattr(b, name)).max()


@pytest.mark.parametrize("suffix", ["urdf", "xml"])
def test_a_locked_joint_is_the_full_model_frozen_at_that_position(suffix):
    require("pinocchio" if suffix == "urdf" else "mujoco")
    path = str(ARM7 / f"arm7.{suffix}")
    full = load_model(path)
    reduced = load_model(path, locked=FINGERS)
    assert full.n == 9 and reduced.n == 7 and reduced.joint_names == tuple(f"joint{i}" for i in range(1, 8))
    free = list(range(7))
    for q7, dq7 in states(7, count=15):
        q, dq = np.concatenate([q7, [0.02, 0.015]]), np.concatenate([dq7, [0.0, 0.0]])
        M, b = full.mass_matrix(q), full.bias(q, dq)
        for m in (reduced, reduced.tree()):
            _close(m.mass_matrix(q7), M[np.ix_(free, free)])
            _close(m.bias(q7, dq7), b[free])


def test_the_locked_urdf_and_mjcf_agree():
    require("pinocchio")
    require("mujoco")
    urdf, mjcf = load_model(str(ARM7 / "arm7.urdf"), locked=FINGERS), load_model(str(ARM7 / "arm7.xml"), locked=FINGERS)
    for q, dq in states(7, count=10):
        _close(urdf.tree().mass_matrix(q), mjcf.tree().mass_matrix(q))
        _close(urdf.bias(q, dq), mjcf.bias(q, dq))


@pytest.mark.parametrize("plant", ["pinocchio", "mujoco"])
def test_the_seven_joint_gripper_arm_runs_with_seven_joint_configs(plant):
    require(plant)
    over = {"sim.t_final": 0.3} if plant == "pinocchio" else {
        "sim.t_final": 0.3, "plant.kind": "mujoco", "plant.model": str(ARM7 / "arm7.xml")}
    r = run(load_config(ARM7 / "config.toml", over))
    assert r.q.shape == (3001, 7) and r.tau.shape == (3001, 7) and np.all(np.isfinite(r.q))
    assert r.info.engine == ("compiled" if plant == "pinocchio" else "python")


def test_what_stays_unsupported_is_named(tmp_path):
    require("pinocchio")
    require("mujoco")
    with pytest.raises(ConfigError, match=r"has no joint 'thumb' \(its joints: \["):
        load_model(str(ARM7 / "arm7.urdf"), locked={"thumb": 0.0})
    with pytest.raises(ConfigError, match="has no joint 'thumb'"):
        load_model(str(ARM7 / "arm7.xml"), locked={"thumb": 0.0})
    with pytest.raises(ConfigError, match="locks every joint"):
        load_model(str(EXAMPLES / "paper-arm" / "arm.urdf"), locked={"joint1": 0.0, "joint2": 0.0})
    with pytest.raises(ConfigError, match="plant.locked_joints applies to URDF/MJCF models"):
        load_config("paper", {"plant.locked_joints": {"joint1": 0.0}})
    text = (EXAMPLES / "paper-arm" / "arm.urdf").read_text()
    (tmp_path / "mimic.urdf").write_text(text.replace('<axis xyz="0 0 1"/>\n    <limit', '<axis xyz="0 0 1"/>\n    '
                                                      '<mimic joint="joint2"/>\n    <limit', 1))
    with pytest.raises(ConfigError, match="joint 'joint1' mimics 'joint2'"):
        load_model(str(tmp_path / "mimic.urdf"))
    with pytest.raises(ConfigError, match="locks every joint"):  # naming one of the pair freezes both
        load_model(str(tmp_path / "mimic.urdf"), locked=["joint1"])
    (tmp_path / "planar.urdf").write_text(text.replace('name="joint2" type="revolute"', 'name="joint2" type="planar"'))
    with pytest.raises(ConfigError, match="joint 'joint2' is of type JointModelPlanar"):
        load_model(str(tmp_path / "planar.urdf"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        with pytest.raises(ConfigError, match="initial.q0 must have shape \\(7,\\)|7"):
            run(load_config(ARM7 / "config.toml", {"sim.t_final": 0.01, "plant.locked_joints": {}}))
