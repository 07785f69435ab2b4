"""The compiled tree dynamics (fosmc.models.tree) against Pinocchio and MuJoCo: M, bias, G and
forward dynamics on every example robot after a seeded perturbation and payload, and on two
made-up trees with what the examples lack (prismatic and unaligned joints, branches, welded
bodies, a jointless body under the world, armature); the compiled loop on a URDF plant equal to
the Python-driven loop through Pinocchio; the real-time step with a URDF nominal model."""

import numpy as np
import pytest

from extras import EXAMPLES, require, states
from fosmc.errors import ConfigError, OptionError
from fosmc.models.uncertainty import Uncertainty

BRANCHED_URDF = """<robot name="branched">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0.1 0.2 0.3"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
  <link name="l1"><inertial><origin xyz="0.05 0.01 0.1" rpy="0.2 0 0.1"/><mass value="2"/>
    <inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.03" iyz="0.002" izz="0.01"/></inertial></link>
  <joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.1 0 0.2" rpy="0 0.3 0"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="50" velocity="1"/></joint>
  <link name="l2"><inertial><origin xyz="0 0.02 0.05"/><mass value="1.2"/>
    <inertia ixx="0.01" ixy="0" ixz="0.001" iyy="0.012" iyz="0" izz="0.008"/></inertial></link>
  <joint name="j5" type="revolute"><parent link="l2"/><child link="l5"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
  <link name="l5"><inertial><origin xyz="0.03 0 0"/><mass value="0.5"/>
    <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.004"/></inertial></link>
  <joint name="j3" type="revolute"><parent link="l1"/><child link="l3"/>
    <origin xyz="0 0.1 0.2" rpy="0.5 0 0"/><axis xyz="0.6 0.8 0"/><limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
  <link name="l3"><inertial><origin xyz="0 0 0.08"/><mass value="0.8"/>
    <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.001"/></inertial></link>
  <joint name="tool_joint" type="fixed"><parent link="l3"/><child link="tool"/><origin xyz="0 0 0.16" rpy="0 0 0.4"/></joint>
  <link name="tool"><inertial><origin xyz="0.01 0 0"/><mass value="0.3"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.003"/></inertial></link>
</robot>
"""

BRANCHED_MJCF = """<mujoco model="branched">
  <option gravity="0.3 -0.2 -9.81"/>
  <worldbody>
    <body name="pedestal" pos="0.1 0 0.05" euler="0 0 0.7">
      <inertial pos="0 0 0" mass="5" diaginertia="0.1 0.1 0.1"/>
      <body name="b1" pos="0 0 0.1" euler="0.1 0.2 0.3">
        <joint name="j1" type="hinge" axis="0 0 1" pos="0.01 0 0"/>
        <inertial pos="0.05 0.01 0.1" euler="0.2 0 0.1" mass="2" diaginertia="0.02 0.03 0.01"/>
        <body name="b2" pos="0.1 0 0.2" euler="0 0.3 0">
          <joint name="j2" type="slide" axis="1 0 0"/>
          <inertial pos="0 0.02 0.05" mass="1.2" diaginertia="0.01 0.012 0.008"/>
          <body name="b5" pos="0 0 0.1">
            <joint name="j5" type="hinge" axis="0 1 0" pos="0 0.02 0" armature="0.01"/>
            <inertial pos="0.03 0 0" mass="0.5" diaginertia="0.002 0.003 0.004"/>
          </body>
        </body>
        <body name="b3" pos="0 0.1 0.2" euler="0.5 0 0">
          <joint name="j3" type="hinge" axis="0.6 0.8 0"/>
          <inertial pos="0 0 0.08" mass="0.8" diaginertia="0.004 0.004 0.001"/>
          <body name="tool" pos="0 0 0.16" euler="0 0 0.4">
            <inertial pos="0.01 0 0" mass="0.3" diaginertia="0.001 0.002 0.003"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

PERTURB = Uncertainty(seed=7, mass=0.3, inertia=0.3, com=0.01, payload_mass=0.8, payload_com=(0.05, 0.0, 0.02))


def _urdf_models():  # every example robot
    return sorted(EXAMPLES.glob("*/*.urdf"))


def _mjcf_models():
    return sorted(EXAMPLES.glob("*/*.xml"))


def _evaluate(tree, q, dq):
    n = tree.n
    M, b, G = np.empty((n, n)), np.empty(n), np.empty(n)
    tree.mass_and_bias(q, dq, M, b)
    tree.mass_and_bias(q, np.zeros(n), np.empty((n, n)), G)
    return M, b, G


def _assert_close(got, want, what):
    """Relative to the largest entry of the whole array: 1e-12."""
    scale = max(np.abs(want).max(), 1e-300)
    assert np.abs(got - want).max() <= 1e-12 * scale, f"{what}: {np.abs(got - want).max() / scale:.2e}"


def _check_against_pinocchio(model):
    pin = require("pinocchio")
    tree = model.tree()
    m, d = model.pin_model, model.pin_model.createData()
    for q, dq in states(model.n, count=30):
        tau = np.sin(np.arange(model.n) + q.sum()) * 3.0
        M, b, G = _evaluate(tree, q, dq)
        x = model.configuration(q)  # (cos, sin) for continuous joints (checked in test_joints.py)
        Mp = pin.crba(m, d, x).copy()
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        _assert_close(M, Mp, "M")
        _assert_close(b, pin.nonLinearEffects(m, d, x, dq) + model.friction.torque(dq), "bias")
        _assert_close(G, pin.computeGeneralizedGravity(m, d, x), "G")
        _assert_close(np.linalg.solve(M, tau - b), pin.aba(m, d, x, dq, tau - model.friction.torque(dq)), "aba")


def _check_against_mujoco(model):
    mj = require("mujoco")
    tree = model.tree()
    m = model.mj_model
    d = mj.MjData(m)
    for q, dq in states(model.n, count=30):
        tau = np.cos(np.arange(model.n) + q.sum()) * 3.0
        M, b, G = _evaluate(tree, q, dq)
        d.qpos[:], d.qvel[:], d.qfrc_applied[:] = q, dq, tau
        mj.mj_forward(m, d)
        Mm = np.empty((model.n, model.n))
        mj.mj_fullM(m, d, Mm)
        _assert_close(M, Mm, "M")
        _assert_close(b, d.qfrc_bias, "bias")
        _assert_close(np.linalg.solve(M, tau - b + d.qfrc_passive), d.qacc, "forward dynamics")
        d.qvel[:] = 0.0
        mj.mj_forward(m, d)
        _assert_close(G, d.qfrc_bias, "G")


@pytest.mark.parametrize("path", _urdf_models(), ids=lambda p: p.name)
def test_the_tree_equals_pinocchio_on_every_example_urdf_perturbed(path):
    require("pinocchio")
    from fosmc.build import load_model

    model = load_model(str(path))
    assert len(_urdf_models()) >= 5
    for variant in (model, model.perturbed(PERTURB)):
        _check_against_pinocchio(variant)
    assert model.perturbed(PERTURB).tree().params[4 + 17] != model.tree().params[4 + 17]  # the masses moved


@pytest.mark.parametrize("path", _mjcf_models(), ids=lambda p: p.name)
def test_the_tree_equals_mujoco_on_every_example_mjcf_perturbed(path):
    require("mujoco")
    from fosmc.build import load_model

    model = load_model(str(path))
    for variant in (model, model.perturbed(PERTURB)):
        _check_against_mujoco(variant)


def test_prismatic_unaligned_branched_and_welded_urdf(tmp_path):
    require("pinocchio")
    from fosmc.models.pinocchio_model import PinocchioModel

    (tmp_path / "b.urdf").write_text(BRANCHED_URDF)
    model = PinocchioModel.from_urdf(tmp_path / "b.urdf", gravity=[0.3, -0.2, -9.81])
    assert model.joint_types == ("revolute", "prismatic", "revolute", "revolute")
    _check_against_pinocchio(model)
    _check_against_pinocchio(model.perturbed(Uncertainty(seed=3, mass=0.2, viscous=(0.1,), coulomb=(0.05,))))


def test_prismatic_branched_welded_mjcf_with_armature(tmp_path):
    require("mujoco")
    from fosmc.models.mujoco_model import MujocoModel

    (tmp_path / "b.xml").write_text(BRANCHED_MJCF)
    model = MujocoModel.from_mjcf(tmp_path / "b.xml")
    assert model.joint_types == ("revolute", "prismatic", "revolute", "revolute")
    _check_against_mujoco(model)


def test_the_compiled_loop_on_a_urdf_plant_equals_the_pinocchio_driven_loop():
    require("pinocchio")
    import warnings

    from fosmc.build import run
    from fosmc.config import load_config
    from fosmc.errors import ConfigWarning

    over = {"plant.kind": "pinocchio", "plant.model": str(EXAMPLES / "arm6" / "arm6.urdf"), "sim.t_final": 1.0}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        compiled = run(load_config(EXAMPLES / "arm6" / "config.toml", {**over, "plant.dynamics": "compiled"}))
        engine = run(load_config(EXAMPLES / "arm6" / "config.toml", {**over, "plant.dynamics": "engine"}))
    assert compiled.info.engine == "compiled" and engine.info.engine == "python"
    for name in ("q", "dq", "tau", "s", "xi"):
        a, b = getattr(compiled, name), getattr(engine, name)
        assert np.abs(a - b).max() <= 1e-9 * np.abs(b).max(), name


def test_the_realtime_step_on_a_urdf_nominal_model_runs_compiled():
    require("pinocchio")
    from fosmc.build import load_model
    from fosmc.controllers.integral_surface import AFoIFxTSM
    from fosmc.realtime import RealTimeController
    from fosmc.references import make_reference

    ref = make_reference("sinusoid", 6, offset=[0.0] * 6, amplitude=[0.3] * 6, frequency=[1.0] * 6, phase=[0.0] * 6)
    taus = {}
    for dynamics in ("compiled", "engine"):
        nominal = load_model(str(EXAMPLES / "arm6" / "arm6.urdf"), dynamics=dynamics)
        rt = RealTimeController(AFoIFxTSM(nominal, control_dt=1e-3, horizon=1.0), ref)
        assert (rt._nominal is None) == (dynamics == "compiled")
        taus[dynamics] = np.array([rt.step(k * 1e-3, q, dq).copy() for k, (q, dq) in enumerate(states(6, count=40))])
    _assert_close(taus["compiled"], taus["engine"], "tau")


def test_what_a_compiled_tree_refuses(tmp_path):
    require("mujoco")
    from fosmc.models.mujoco_model import MujocoModel
    from fosmc.models.tree import MAX_JOINTS, TreeJoint, pack

    two = BRANCHED_MJCF.replace('<joint name="j2" type="slide" axis="1 0 0"/>',
                                '<joint name="j2" type="slide" axis="1 0 0"/><joint name="j2b" type="hinge" axis="0 1 0"/>')
    (tmp_path / "two.xml").write_text(two)
    with pytest.raises(ConfigError, match="body 'b2' carries several joints"):
        MujocoModel.from_mjcf(tmp_path / "two.xml").tree()
    j = TreeJoint("a", -1, "revolute", np.eye(3), np.zeros(3), np.array([0, 0, 1.0]), 1.0, np.zeros(3), np.eye(3))
    with pytest.raises(ConfigError, match=f"1 to {MAX_JOINTS} joints"):
        pack([j] * (MAX_JOINTS + 1), [0, 0, -9.81])
    with pytest.raises(ConfigError, match="joint 'b': its parent \\(1\\) must come before it"):
        pack([j, TreeJoint("b", 1, "revolute", np.eye(3), np.zeros(3), np.array([0, 0, 1.0]), 1.0, np.zeros(3),
                           np.eye(3))], [0, 0, -9.81])
    with pytest.raises(OptionError, match="plant.dynamics"):
        MujocoModel.from_mjcf(EXAMPLES / "arm3" / "arm3.xml", dynamics="fast")
