"""URDF models through Pinocchio against the closed form and against mechanics."""

import numpy as np
import pytest

from extras import EXAMPLES, require, states

pin = require("pinocchio")

from fosmc.errors import ConfigError  # noqa: E402
from fosmc.models import TwoLinkArm  # noqa: E402
from fosmc.models.pinocchio_model import PinocchioModel  # noqa: E402
from fosmc.models.uncertainty import Uncertainty  # noqa: E402

PAPER_URDF = EXAMPLES / "paper-arm" / "arm.urdf"
PAPER_G = [0.0, -9.8, 0.0]


def test_paper_arm_urdf_equals_the_closed_form():
    model, arm = PinocchioModel.from_urdf(PAPER_URDF, gravity=PAPER_G), TwoLinkArm((0.4, 1.2))
    assert model.n == 2 and model.joint_names == ("joint1", "joint2")
    for q, dq in states(2):
        np.testing.assert_allclose(model.mass_matrix(q), arm.mass_matrix(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(model.coriolis_matrix(q, dq), arm.coriolis_matrix(q, dq), rtol=0, atol=1e-12)
        np.testing.assert_allclose(model.gravity(q), arm.gravity(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(model.bias(q, dq), arm.bias(q, dq), rtol=0, atol=1e-12)


def test_paper_arm_urdf_perturbed_equals_the_perturbed_closed_form():
    u = Uncertainty(seed=4, mass=0.3, inertia=0.3, mass_scale=(1.25,), payload_mass=0.5, payload_com=(1.7, 0, 0))
    model = PinocchioModel.from_urdf(PAPER_URDF, gravity=PAPER_G).perturbed(u)
    arm = TwoLinkArm((0.4, 1.2)).perturbed(u)
    for q, dq in states(2, 20):
        np.testing.assert_allclose(model.mass_matrix(q), arm.mass_matrix(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(model.bias(q, dq), arm.bias(q, dq), rtol=0, atol=1e-12)


def mass_matrix_rate(model, q, dq, eps=1e-3):
    """dM/dt along dq by the 4th-order central difference (error ~ eps^4)."""
    M = lambda s: model.mass_matrix(q + s * dq)  # noqa: E731
    return (-M(2 * eps) + 8 * M(eps) - 8 * M(-eps) + M(-2 * eps)) / (12 * eps)


@pytest.mark.parametrize("name", ["arm3", "arm6"])
def test_mdot_minus_2c_is_skew_symmetric(name):
    model = PinocchioModel.from_urdf(EXAMPLES / name / f"{name}.urdf")
    for q, dq in states(model.n, 20):
        N = mass_matrix_rate(model, q, dq) - 2 * model.coriolis_matrix(q, dq)
        scale = np.abs(model.mass_matrix(q)).max() * np.abs(dq).max()
        np.testing.assert_allclose(N + N.T, 0.0, atol=1e-9 * scale)
        np.testing.assert_allclose(model.coriolis_matrix(q, dq) @ dq + model.gravity(q), model.bias(q, dq),
                                   atol=1e-12 * (1 + np.abs(model.bias(q, dq)).max()))


def test_forward_dynamics_inverts_the_mass_matrix():
    model = PinocchioModel.from_urdf(EXAMPLES / "arm6" / "arm6.urdf").perturbed(Uncertainty(viscous=(0.3,), coulomb=(0.1,)))
    rng = np.random.default_rng(3)
    for q, dq in states(6, 20):
        tau = rng.normal(size=6)
        qdd = model.forward_dynamics(q, dq, tau)
        np.testing.assert_allclose(model.mass_matrix(q) @ qdd + model.bias(q, dq), tau, atol=1e-9)


def test_unsupported_joints_are_rejected_by_name(tmp_path):
    text = PAPER_URDF.read_text().replace('name="joint2" type="revolute"', 'name="joint2" type="planar"')
    (tmp_path / "c.urdf").write_text(text)
    with pytest.raises(ConfigError, match=r"joint 'joint2' is of type JointModelPlanar; fosmc supports revolute, "
                                          r"continuous and prismatic"):
        PinocchioModel.from_urdf(tmp_path / "c.urdf")
    with pytest.raises(ConfigError, match="no such URDF file"):
        PinocchioModel.from_urdf(tmp_path / "missing.urdf")
    with pytest.raises(ConfigError, match="plant.gravity must be 3 numbers"):
        PinocchioModel.from_urdf(PAPER_URDF, gravity=[0, 1])


def test_gravity_option_sets_the_direction():
    model = PinocchioModel.from_urdf(PAPER_URDF, gravity=[0.0, 9.8, 0.0])  # gravity flipped: G flips
    q = np.array([0.3, 0.4])
    np.testing.assert_allclose(model.gravity(q), -TwoLinkArm((0.4, 1.2)).gravity(q), atol=1e-12)
