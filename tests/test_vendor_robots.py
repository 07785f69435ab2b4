"""Vendor robot descriptions as shipped (the URDFs of the ``example-robot-data`` package on PyPI):
every fixed-base arm in it runs one second of closed loop; the Franka Panda with its fingers
frozen (either finger named, as a mapping or a list) through ``fosmc run`` and ``fosmc
animate``; what fosmc refuses is refused by name."""

import json
import os
import subprocess
import sys
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path

import numpy as np
import pytest

from extras import require

require("pinocchio")

from fosmc.build import load_model, run  # noqa: E402
from fosmc.config import config_from_dict  # noqa: E402
from fosmc.errors import ConfigError  # noqa: E402


def _robots() -> Path:
    try:
        return Path(distribution("example-robot-data").locate_file("cmeel.prefix/share/example-robot-data/robots"))
    except PackageNotFoundError:
        if os.environ.get("FOSMC_REQUIRE_EXTRAS") == "1":
            raise
        pytest.skip("example-robot-data is not installed", allow_module_level=True)


ROBOTS = _robots()
PANDA = ROBOTS / "panda_description" / "urdf" / "panda.urdf"

# every fixed-base arm of example-robot-data 6 (file -> joints to freeze); the legged robots,
# humanoids and hands load too, but a tracking run of a floating body fixed at its base is not
# a test of anything
ARMS = {
    "double_pendulum_description/urdf/double_pendulum.urdf": [],
    "double_pendulum_description/urdf/double_pendulum_continuous.urdf": [],
    "double_pendulum_description/urdf/double_pendulum_simple.urdf": [],
    "asr_twodof_description/urdf/TwoDofs.urdf": [],
    "finger_edu_description/robots/finger_edu.urdf": [],
    "kinova_description/robots/kinova.urdf": [],
    "panda_description/urdf/panda.urdf": ["panda_finger_joint1"],
    "panda_description/urdf/panda_collision.urdf": ["panda_finger_joint2"],
    "so_arm_description/urdf/so100.urdf": [],
    "so_arm_description/urdf/so101.urdf": [],
    "ur_description/urdf/ur3_robot.urdf": [],
    "ur_description/urdf/ur3_joint_limited_robot.urdf": [],
    "ur_description/urdf/ur3_gripper.urdf": [],
    "ur_description/urdf/ur5_robot.urdf": [],
    "ur_description/urdf/ur5_joint_limited_robot.urdf": [],
    "ur_description/urdf/ur5_gripper.urdf": [],
    "ur_description/urdf/ur10_robot.urdf": [],
    "ur_description/urdf/ur10_joint_limited_robot.urdf": [],
    "xarm_description/urdf/xarm7.urdf": [],
    "z1_description/urdf/z1.urdf": [],
    "talos_data/robots/talos_left_arm.urdf": ["gripper_left_joint"],
}
# what fosmc refuses, and the words of the reason
REFUSED = {
    "ur_description/urdf/ur3.urdf": "Pinocchio could not read it",  # a xacro fragment: no <robot name>
    "hector_description/robots/quadrotor_base.urdf": "has no joint that moves",
    "iris_description/robots/iris_simple.urdf": "has no joint that moves",
    "panda_description/urdf/panda.urdf": "mimics 'panda_finger_joint1'",  # without a lock
    "baxter_description/urdf/baxter.urdf": "mimics",
}


def _tracking_config(path: Path, lock: list[str], t_final: float = 1.0, **extra) -> dict:
    """A sinusoid around the middle of each joint's limits (0 where it has none), from a start
    off it."""
    m = load_model(str(path), locked=lock or None)
    lo, hi = (np.asarray(v, dtype=float) for v in m.position_limits())
    bounded = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
    mid = 0.5 * (np.where(bounded, lo, 0.0) + np.where(bounded, hi, 0.0))
    span = np.where(bounded, np.where(bounded, hi, 1.0) - np.where(bounded, lo, -1.0), 2.0)
    return {"name": path.stem, "sim": {"dt": 1e-4, "t_final": t_final},
            "plant": {"kind": "pinocchio", "model": str(path), "locked_joints": lock},
            "controller": {"kind": "afoifxtsm", "sigma3": 0.3},
            "reference": {"kind": "sinusoid", "offset": mid.tolist(), "amplitude": np.minimum(0.1 * span, 0.3).tolist(),
                          "frequency": [0.5] * m.n, "phase": [0.0] * m.n},
            "disturbance": {"kind": "none"},
            "initial": {"q0": (mid + 0.05 * np.minimum(span, 1.0)).tolist(), "dq0": [0.0] * m.n}, **extra}


@pytest.mark.parametrize("rel", list(ARMS))
def test_every_vendor_arm_runs_a_second_of_closed_loop(rel):
    path = ROBOTS / rel
    r = run(config_from_dict(_tracking_config(path, ARMS[rel])))
    assert r.info.status == "ok" and r.info.engine == "compiled"
    assert np.abs(r.e1[-1]).max() < 1e-6  # the exact model: the sliding phase is reached within the second


@pytest.mark.parametrize("rel, words", list(REFUSED.items()))
def test_what_fosmc_cannot_run_is_refused_by_name(rel, words):
    with pytest.raises(ConfigError, match=words):
        load_model(str(ROBOTS / rel))


@pytest.mark.parametrize("lock", [["panda_finger_joint1"], ["panda_finger_joint2"],
                                  {"panda_finger_joint1": 0.01}, {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}])
def test_the_panda_loads_with_either_finger_named(lock):
    m = load_model(str(PANDA), locked=lock)
    assert m.n == 7 and m.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    # the mimic partner follows its leader (multiplier 1, offset 0)
    assert m.locked["panda_finger_joint1"] == m.locked["panda_finger_joint2"]
    if isinstance(lock, dict) and "panda_finger_joint1" in lock:
        assert m.locked["panda_finger_joint1"] == lock["panda_finger_joint1"]


def test_a_list_of_names_freezes_each_at_zero_or_its_nearer_limit():
    m = load_model(str(PANDA), locked=["panda_finger_joint1", "panda_joint4", "panda_joint1"])
    # joint 4's limits are [-3.0718, -0.0698]: 0 is outside them
    assert m.locked["panda_joint4"] == pytest.approx(-0.0698) and m.locked["panda_joint1"] == 0.0
    assert m.n == 5


def _fosmc(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "fosmc.cli", *args], capture_output=True, text=True, cwd=cwd)


def test_panda_through_the_command_line(tmp_path):
    import tomli_w

    cfg = _tracking_config(PANDA, ["panda_finger_joint1"], t_final=0.3, sensor={"q_resolution": 0.0})
    (tmp_path / "panda.toml").write_text(tomli_w.dumps(cfg))
    p = _fosmc("model", "inspect", str(PANDA), "--lock", "panda_finger_joint1=0", "--json")
    assert p.returncode == 0, p.stderr
    info = json.loads(p.stdout)
    assert info["n_joints"] == 7 and info["locked_joints"] == {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    p = _fosmc("run", str(tmp_path / "panda.toml"), "--out", str(tmp_path / "run"), "--no-plots")
    assert p.returncode == 0, p.stderr
    p = _fosmc("animate", str(tmp_path / "run"), "--out", str(tmp_path / "panda.gif"), "--every", "300")
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "panda.gif").stat().st_size > 1000
    p = _fosmc("model", "inspect", str(PANDA))
    assert p.returncode == 2 and "plant.locked_joints = ['panda_finger_joint1']" in p.stderr
    assert "Traceback" not in p.stderr
