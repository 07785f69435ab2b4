"""MJCF models and the MuJoCo plant against the closed form and against Pinocchio."""

import numpy as np
import pytest

from extras import EXAMPLES, require, states

mujoco = require("mujoco")

from fosmc.config import load_config  # noqa: E402
from fosmc.errors import ConfigError  # noqa: E402
from fosmc.models import TwoLinkArm  # noqa: E402
from fosmc.models.mujoco_model import MujocoModel  # noqa: E402
from fosmc.models.uncertainty import Uncertainty  # noqa: E402
from fosmc.plants.mujoco_plant import MujocoPlant  # noqa: E402
from fosmc.plants.rk4 import CompiledPlant  # noqa: E402
from fosmc.build import run  # noqa: E402

PAPER_MJCF = EXAMPLES / "paper-arm" / "arm.xml"


def raw_mass_and_bias(path, q, dq):
    """M by mj_fullM and qfrc_bias straight from MuJoCo, without fosmc's wrapper."""
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = q, dq
    mujoco.mj_forward(m, d)
    M = np.empty((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    return M, d.qfrc_bias.copy()


def test_paper_arm_mjcf_equals_the_closed_form():
    arm, model = TwoLinkArm((0.4, 1.2)), MujocoModel.from_mjcf(PAPER_MJCF)
    for q, dq in states(2):
        M, b = raw_mass_and_bias(PAPER_MJCF, q, dq)
        np.testing.assert_allclose(M, arm.mass_matrix(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(b, arm.bias(q, dq), rtol=0, atol=1e-12)
        np.testing.assert_allclose(model.mass_matrix(q), M, rtol=0, atol=1e-15)
        np.testing.assert_allclose(model.coriolis_matrix(q, dq), arm.coriolis_matrix(q, dq), rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["arm3", "arm6"])
@pytest.mark.parametrize("perturb", [False, True])
def test_mjcf_and_urdf_of_the_examples_agree(name, perturb):
    """The same robot through MuJoCo and through Pinocchio, also after the same seeded
    perturbation and payload (3-D centres and products of inertia)."""
    from fosmc.models.pinocchio_model import PinocchioModel

    require("pinocchio")
    jm, pm = MujocoModel.from_mjcf(EXAMPLES / name / f"{name}.xml"), PinocchioModel.from_urdf(EXAMPLES / name / f"{name}.urdf")
    if perturb:
        u = Uncertainty(seed=5, mass=0.3, inertia=0.3, com=0.02, payload_mass=1.0, payload_com=(0.05, 0.1, 0.0),
                        payload_inertia=(0.001, 0.002, 0.003))
        jm, pm = jm.perturbed(u), pm.perturbed(u)
    for q, dq in states(jm.n, 20):
        scale = 1 + np.abs(pm.bias(q, dq)).max()
        np.testing.assert_allclose(jm.mass_matrix(q), pm.mass_matrix(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(jm.bias(q, dq), pm.bias(q, dq), rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(jm.coriolis_matrix(q, dq), pm.coriolis_matrix(q, dq), rtol=0, atol=1e-12 * scale)


def test_closed_loop_on_mujoco_matches_the_closed_form_plant():
    """The paper's AFoIFxTSM run, 10 s: MuJoCo's RK4 on the MJCF arm vs the closed-form RK4
    (both with the disturbance held per step, MuJoCo's way). Same gains; the nominal model is the
    MJCF through MuJoCo on one side and the closed form on the other (equal to rounding)."""
    common = {"uncertainty.mass_scale": 1.25, "controller.nominal_masses": [0.4, 1.2]}
    mj = load_config("paper", {**common, "plant.kind": "mujoco", "plant.model": str(PAPER_MJCF)})
    cf = load_config("paper", {**common, "plant.masses": [0.4, 1.2], "disturbance.hold": "step"})
    a, b = run(mj), run(cf)
    assert a.info.disturbance_hold == "step" and a.e1.shape == (100_001, 2)
    assert np.abs(a.e1 - b.e1).max() <= 1e-8
    assert np.abs(a.e1[-1]).max() < 1e-3  # and the run tracks


def test_mujoco_plant_step_equals_closed_form_rk4_with_viscous_friction():
    arm = TwoLinkArm((0.4, 1.2), viscous=(0.3, 0.6))
    model = MujocoModel.from_mjcf(PAPER_MJCF).perturbed(Uncertainty(viscous=(0.3, 0.6)))
    h = 1e-3
    mj_plant, cf_plant = MujocoPlant(model, h), CompiledPlant(arm)
    rng = np.random.default_rng(2)
    for q, dq in states(2, 30):
        tau, td = rng.normal(scale=5, size=2), rng.normal(size=2)
        held = np.tile(td, (3, 1))
        a, b = (np.empty(2), np.empty(2)), (np.empty(2), np.empty(2))
        mj_plant.step(q, dq, tau, held, h, *a)
        cf_plant.step(q, dq, tau, held, h, *b)
        np.testing.assert_allclose(a[0], b[0], rtol=0, atol=1e-13)
        np.testing.assert_allclose(a[1], b[1], rtol=0, atol=1e-11)


def mjcf_with(actuator_xml: str) -> str:
    text = PAPER_MJCF.read_text()
    start, end = text.index("<actuator>"), text.index("</actuator>") + len("</actuator>")
    return text[:start] + actuator_xml + text[end:]


@pytest.mark.parametrize(("actuators", "match"), [
    ('<actuator><motor joint="joint1" gear="0"/><motor joint="joint2"/></actuator>', "needs a nonzero gear"),
    ('<actuator><position joint="joint1"/><motor joint="joint2"/></actuator>', "has a bias: it is a position or velocity servo"),
    ('<actuator><general joint="joint1" gaintype="affine" gainprm="1 2 0"/><motor joint="joint2"/></actuator>',
     "must have a fixed nonzero gain"),
    ('<actuator><motor joint="joint1"/></actuator>', "need one motor per joint"),
    ('<actuator><motor joint="joint1"/><motor joint="joint1"/></actuator>', "a second motor on the same joint"),
])
def test_actuators_that_would_not_apply_the_torque_are_rejected(tmp_path, actuators, match):
    path = tmp_path / "arm.xml"
    path.write_text(mjcf_with(actuators))
    with pytest.raises(ConfigError, match=match):
        MujocoPlant(MujocoModel.from_mjcf(path), 1e-4)


def test_geared_motors_apply_the_commanded_joint_torque(tmp_path):
    """A vendor's geared motor (gear 50, gain 0.2, ctrlrange in motor units): the plant writes
    ctrl = tau / (gear gain), so the step equals the unit motor's; the torque limits read from
    the file are in joint units."""
    path = tmp_path / "geared.xml"
    path.write_text(mjcf_with('<actuator><general joint="joint1" gear="50" gainprm="0.2" ctrlrange="-4 4" '
                              'ctrllimited="true"/><motor joint="joint2" gear="-3"/></actuator>'))
    model = MujocoModel.from_mjcf(path)
    np.testing.assert_allclose(model.torque_limits(), [40.0, np.inf])
    h, q, dq, tau = 1e-3, np.array([0.2, 0.4]), np.array([0.5, -0.1]), np.array([3.0, -1.0])
    held = np.tile([0.1, 0.2], (3, 1))
    a, b = (np.empty(2), np.empty(2)), (np.empty(2), np.empty(2))
    MujocoPlant(model, h).step(q, dq, tau, held, h, *a)
    MujocoPlant(MujocoModel.from_mjcf(PAPER_MJCF), h).step(q, dq, tau, held, h, *b)
    np.testing.assert_allclose(a[0], b[0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(a[1], b[1], rtol=1e-14, atol=1e-14)


def test_limited_actuators_need_a_box_inside_their_ranges(tmp_path):
    """MuJoCo would clamp a torque outside ctrlrange itself, unlogged (tests/test_model_limits.py
    runs such models with actuator.torque_limit = "model")."""
    path = tmp_path / "arm.xml"
    path.write_text(mjcf_with('<actuator><motor joint="joint1" ctrlrange="-1 1" ctrllimited="true"/>'
                              '<motor joint="joint2"/></actuator>'))
    plant = MujocoPlant(MujocoModel.from_mjcf(path), 1e-4)
    with pytest.raises(ConfigError, match="actuator.torque_limit = 'model'"):
        plant.check_torque_box(np.full(2, np.inf))
    plant.check_torque_box(np.array([1.0, 50.0]))


def test_model_without_actuators_takes_torque_as_applied_force(tmp_path):
    path = tmp_path / "bare.xml"
    path.write_text(mjcf_with(""))
    h, q, dq, tau = 1e-3, np.array([0.2, 0.4]), np.array([0.5, -0.1]), np.array([3.0, -1.0])
    held = np.tile([0.1, 0.2], (3, 1))
    a, b = (np.empty(2), np.empty(2)), (np.empty(2), np.empty(2))
    MujocoPlant(MujocoModel.from_mjcf(path), h).step(q, dq, tau, held, h, *a)
    MujocoPlant(MujocoModel.from_mjcf(PAPER_MJCF), h).step(q, dq, tau, held, h, *b)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def test_unsupported_joints_and_bad_files_are_rejected(tmp_path):
    free = tmp_path / "free.xml"
    free.write_text('<mujoco><worldbody><body><freejoint/><geom size="0.1"/></body></worldbody></mujoco>')
    with pytest.raises(ConfigError, match="mjJNT_FREE; fosmc supports hinge and slide"):
        MujocoModel.from_mjcf(free)
    broken = tmp_path / "broken.xml"
    broken.write_text("<mujoco><worldbody><body>")
    with pytest.raises(ConfigError, match="MuJoCo could not compile it"):
        MujocoModel.from_mjcf(broken)


def test_plant_forces_rk4_and_the_control_step_and_stage_hold_is_refused():
    model = MujocoModel.from_mjcf(PAPER_MJCF)
    plant = MujocoPlant(model, 2e-4)
    assert plant._m.opt.integrator == int(mujoco.mjtIntegrator.mjINT_RK4) and plant._m.opt.timestep == 2e-4
    assert model.mj_model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    cfg = load_config("paper", {"plant.kind": "mujoco", "plant.model": str(PAPER_MJCF), "disturbance.hold": "stage",
                                "sim.t_final": 0.01})
    with pytest.raises(ValueError, match="'stage' is not possible with MujocoPlant"):
        run(cfg)
