"""actuator.torque_limit = "model": the URDF's <limit effort> (Pinocchio) and the MJCF's
ctrlrange / forcerange / actuatorfrcrange (MuJoCo) become the run's torque box, and a MuJoCo
model that would clamp torques itself is only accepted with a box inside its ranges."""

import re
from pathlib import Path

import numpy as np
import pytest

from fosmc.build import build_scenario, run
from fosmc.config import load_config
from fosmc.errors import ConfigError

ARM3 = Path(__file__).resolve().parents[1] / "examples" / "arm3"
SHORT = {"sim.t_final": 0.05, "uncertainty.mass": 0.0, "uncertainty.inertia": 0.0, "uncertainty.payload_mass": 0.0}


def _urdf(tmp_path, efforts):
    text = (ARM3 / "arm3.urdf").read_text()
    it = iter(efforts)
    text = re.sub(r'effort="[^"]*"', lambda _: f'effort="{next(it)}"', text)
    path = tmp_path / "arm3.urdf"
    path.write_text(text)
    return path


def _mjcf(tmp_path, motors, joint_attr=""):
    text = (ARM3 / "arm3.xml").read_text()
    for i, attrs in enumerate(motors, start=1):
        text = text.replace(f'<motor name="motor{i}" joint="joint{i}" gear="1"/>',
                            f'<motor name="motor{i}" joint="joint{i}" gear="1" {attrs}/>')
    if joint_attr:
        text = text.replace('name="joint2"', f'name="joint2" {joint_attr}', 1)
    path = tmp_path / "arm3.xml"
    path.write_text(text)
    return path


def test_urdf_effort_limits_are_the_box(tmp_path):
    pytest.importorskip("pinocchio")
    path = _urdf(tmp_path, [30, 25, 12])
    over = {**SHORT, "plant.kind": "pinocchio", "plant.model": str(path), "actuator.torque_limit": "model",
            "controller.discretization": "implicit"}
    sc = build_scenario(load_config(ARM3 / "config.toml", over))
    assert sc.spec.actuator.torque_limit == (30.0, 25.0, 12.0)
    np.testing.assert_array_equal(sc.controller.torque_limit, [30.0, 25.0, 12.0])  # the implicit law projects onto it
    r = run(load_config(ARM3 / "config.toml", over))
    assert np.all(np.abs(r.tau) <= [30.0, 25.0, 12.0])


def test_model_limits_name_a_joint_without_one(tmp_path):
    pytest.importorskip("mujoco")
    path = _mjcf(tmp_path, ['ctrlrange="-20 20" ctrllimited="true"', "", ""])
    with pytest.raises(ConfigError, match=r"no torque limit for joint\(s\) \['joint2', 'joint3'\]"):
        build_scenario(load_config(ARM3 / "config.toml", {**SHORT, "plant.model": str(path),
                                                          "actuator.torque_limit": "model"}))


def test_mjcf_with_every_joint_limited(tmp_path):
    pytest.importorskip("mujoco")
    path = _mjcf(tmp_path, ['ctrlrange="-20 20" ctrllimited="true"', 'forcerange="-15 18" forcelimited="true"',
                            'ctrlrange="-5 7" ctrllimited="true"'], joint_attr='actuatorfrcrange="-9 9"')
    base = {**SHORT, "plant.model": str(path)}
    cfg = load_config(ARM3 / "config.toml", {**base, "actuator.torque_limit": "model"})
    assert build_scenario(cfg).spec.actuator.torque_limit == (20.0, 9.0, 5.0)
    r = run(cfg)
    assert np.all(np.abs(r.tau) <= [20.0, 9.0, 5.0])
    # without a box, or with one wider than the MJCF's, MuJoCo would clamp what fosmc logs as applied
    for limit in (None, 25.0):
        with pytest.raises(ConfigError, match="actuator.torque_limit = 'model'"):
            build_scenario(load_config(ARM3 / "config.toml", {**base, "actuator.torque_limit": limit}))
    build_scenario(load_config(ARM3 / "config.toml", {**base, "actuator.torque_limit": 4.0}))  # inside: fine


def test_model_limits_need_a_model_file():
    with pytest.raises(ConfigError, match="URDF or MJCF"):
        build_scenario(load_config("paper", {"actuator.torque_limit": "model", "sim.t_final": 0.01}))
