"""Uncertainty as data: rigid-body fusion, seeded draws, friction, the two-link arm's version."""

import numpy as np
import pytest

from fosmc.errors import ConfigError
from fosmc.models import TwoLinkArm
from fosmc.models.uncertainty import Friction, Inertial, Uncertainty
from fosmc.plants.rk4 import CompiledPlant, RK4Plant


def cloud_inertial(points, masses):
    """Mass, centre and inertia about the centre of a cloud of point masses, summed directly."""
    m = masses.sum()
    c = (masses[:, None] * points).sum(0) / m
    d = points - c
    inertia = sum(mi * (di @ di * np.eye(3) - np.outer(di, di)) for mi, di in zip(masses, d))
    return Inertial(m, c, inertia)


def test_fused_bodies_equal_the_union_of_their_point_masses():
    rng = np.random.default_rng(0)
    for _ in range(20):
        pa, pb = rng.normal(size=(7, 3)), rng.normal(size=(5, 3)) + 1.0
        ma, mb = rng.uniform(0.1, 2, 7), rng.uniform(0.1, 2, 5)
        fused = cloud_inertial(pa, ma).fused(cloud_inertial(pb, mb))
        whole = cloud_inertial(np.vstack([pa, pb]), np.concatenate([ma, mb]))
        assert fused.mass == pytest.approx(whole.mass, rel=1e-14)
        np.testing.assert_allclose(fused.com, whole.com, atol=1e-13)
        np.testing.assert_allclose(fused.inertia, whole.inertia, atol=1e-12)


def test_draw_is_seeded_bounded_and_identity_when_off():
    u = Uncertainty(seed=7, mass=0.3, inertia=0.2, com=0.01, mass_scale=(1.0, 2.0, 1.0))
    a, b = u.draw(3), u.draw(3)
    np.testing.assert_array_equal(a.mass_factor, b.mass_factor)
    assert not np.array_equal(a.mass_factor, Uncertainty(seed=8, mass=0.3).draw(3).mass_factor)
    base = np.array([1.0, 2.0, 1.0])
    assert np.all(np.abs(a.mass_factor / base - 1) <= 0.3) and np.all(np.abs(a.inertia_factor - 1) <= 0.2)
    assert np.all(np.abs(a.com_shift) <= 0.01)
    off = Uncertainty().draw(4)
    np.testing.assert_array_equal(off.mass_factor, 1.0)
    np.testing.assert_array_equal(off.com_shift, 0.0)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"mass": 1.0}, r"uncertainty.mass = 1.0 is out of range"),
    ({"inertia": -0.1}, r"uncertainty.inertia"),
    ({"com": -1.0}, r"uncertainty.com"),
    ({"payload_mass": -1.0}, r"uncertainty.payload_mass"),
    ({"payload_com": (1.0, 2.0)}, r"uncertainty.payload_com must be a list of 3"),
    ({"viscous": (-1.0,)}, r"uncertainty.viscous"),
    ({"mass_scale": (0.0,)}, r"uncertainty.mass_scale"),
])
def test_bad_uncertainty_names_the_field(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        Uncertainty(**kwargs)


def test_per_joint_lengths_are_checked():
    with pytest.raises(ConfigError, match="uncertainty.viscous must hold 1 or 3"):
        Uncertainty(viscous=(1.0, 2.0)).friction(3)
    with pytest.raises(ConfigError, match="uncertainty.mass_scale must hold 1 or 2"):
        Uncertainty(mass_scale=(1.0, 2.0, 3.0)).draw(2)


def test_two_link_perturbation_matches_the_closed_form_parallel_axis():
    arm = TwoLinkArm((0.4, 1.2))
    u = Uncertainty(seed=2, mass=0.3, inertia=0.3, payload_mass=0.7, payload_com=(1.7, 0.0, 0.0),
                    payload_inertia=(0.0, 0.0, 0.02))
    true = arm.perturbed(u)
    d = u.draw(2)
    m1, m2 = 0.4 * d.mass_factor[0], 1.2 * d.mass_factor[1]
    J2 = 5.0 * d.inertia_factor[1]
    mt = m2 + 0.7
    r2 = (m2 * 0.85 + 0.7 * 1.7) / mt
    J2t = J2 + m2 * (0.85 - r2) ** 2 + 0.7 * (1.7 - r2) ** 2 + 0.02
    assert true.masses == pytest.approx((m1, mt), rel=1e-15)
    assert (true.r2, true.J1, true.J2) == pytest.approx((r2, 5.0 * d.inertia_factor[0], J2t), rel=1e-14)
    assert arm.perturbed(Uncertainty()) == arm


def test_two_link_rejects_what_the_planar_model_cannot_hold():
    with pytest.raises(ConfigError, match="centre of mass on the link axis"):
        TwoLinkArm().perturbed(Uncertainty(payload_mass=1.0, payload_com=(1.0, 0.2, 0.0)))


def test_friction_torque_and_the_compiled_plant_with_friction():
    f = Friction((0.5, 0.1), (0.3, 0.2))
    dq = np.array([[1.0, -2.0], [0.0, 0.5], [-1.0, 0.0]])
    np.testing.assert_allclose([f.torque(v) for v in dq], [[0.8, -0.4], [0.0, 0.25], [-0.8, 0.0]])
    arm = TwoLinkArm(viscous=(0.5, 0.1), coulomb=(0.3, 0.2))
    rng = np.random.default_rng(1)
    for _ in range(20):
        q, v = rng.normal(size=2), rng.normal(size=2)
        np.testing.assert_allclose(arm.bias(q, v), TwoLinkArm().bias(q, v) + f.torque(v), atol=1e-13)
        tau, td = rng.normal(size=2), rng.normal(size=(3, 2))
        out_c, out_p = (np.empty(2), np.empty(2)), (np.empty(2), np.empty(2))
        CompiledPlant(arm).step(q, v, tau, td, 1e-3, *out_c)
        RK4Plant(arm).step(q, v, tau, td, 1e-3, *out_p)
        np.testing.assert_allclose(out_c[0], out_p[0], atol=1e-14)
        np.testing.assert_allclose(out_c[1], out_p[1], atol=1e-12)


def test_viscous_friction_dissipates_exactly_the_friction_work():
    """Unforced arm without gravity: E(0) - E(T) = integral of dq^T B dq (energy balance)."""
    B = np.array([0.4, 0.8])
    arm = TwoLinkArm(g=0.0, viscous=tuple(B))
    plant, q, v, h = CompiledPlant(arm), np.array([0.3, 0.5]), np.array([2.0, -1.0]), 1e-3
    energy, power = [], []
    for _ in range(3000):
        energy.append(0.5 * v @ arm.mass_matrix(q) @ v)
        power.append(v @ (B * v))
        qn, vn = np.empty(2), np.empty(2)
        plant.step(q, v, np.zeros(2), np.zeros((3, 2)), h, qn, vn)
        q, v = qn, vn
    energy, power = np.array(energy), np.array(power)
    assert np.all(np.diff(energy) < 0)
    work = np.concatenate([[0.0], np.cumsum(0.5 * h * (power[1:] + power[:-1]))])
    np.testing.assert_allclose(energy[0] - energy, work, atol=1e-6 * energy[0])


VISCOUS, COULOMB, SMOOTHING = np.array([0.5, 0.1]), np.array([0.3, 0.2]), np.array([0.05, 0.2])


def _smooth_friction(v, viscous=VISCOUS, coulomb=COULOMB, eps=SMOOTHING):
    """viscous dq + fc tanh(dq / eps), written out."""
    return viscous * v + coulomb * np.tanh(v / eps)


def _velocities(rng, n, count=30):
    """Velocities around the smoothing scale (where tanh and sign differ) and far from it, and 0."""
    return [np.zeros(n)] + [rng.normal(size=n) * s for s in (0.02, 0.1, 1.0) for _ in range(count // 3)]


def test_smooth_coulomb_friction_of_the_two_link_arm_against_numpy():
    arm = TwoLinkArm(viscous=tuple(VISCOUS), coulomb=tuple(COULOMB), coulomb_smoothing=tuple(SMOOTHING))
    rng = np.random.default_rng(4)
    for v in _velocities(rng, 2):
        q = rng.normal(size=2)
        np.testing.assert_allclose(arm.bias(q, v), TwoLinkArm().bias(q, v) + _smooth_friction(v), rtol=0, atol=1e-12)
        np.testing.assert_allclose(arm.friction.torque(v), _smooth_friction(v), rtol=0, atol=1e-15)
        tau, td = rng.normal(size=2), rng.normal(size=(3, 2))
        out_c, out_p = (np.empty(2), np.empty(2)), (np.empty(2), np.empty(2))
        CompiledPlant(arm).step(q, v, tau, td, 1e-3, *out_c)  # the scalar RK4 path
        RK4Plant(arm).step(q, v, tau, td, 1e-3, *out_p)  # RK4 over the model's mass_and_bias
        np.testing.assert_allclose(out_c[0], out_p[0], atol=1e-14)
        np.testing.assert_allclose(out_c[1], out_p[1], atol=1e-12)
    # through the config's keys: one eps for both joints; eps = 0 keeps the sign model exactly
    u = Uncertainty(viscous=tuple(VISCOUS), coulomb=tuple(COULOMB), coulomb_smoothing=(0.1,))
    assert TwoLinkArm().perturbed(u).friction.smoothing == (0.1, 0.1)
    sign = TwoLinkArm().perturbed(Uncertainty(viscous=tuple(VISCOUS), coulomb=tuple(COULOMB)))
    assert sign.friction.smoothing == () and sign.packed[13:].tolist() == [0.0, 0.0]
    v = np.array([0.01, -0.01])
    np.testing.assert_array_equal(sign.friction.torque(v), VISCOUS * v + COULOMB * np.sign(v))


def test_smooth_coulomb_friction_of_a_urdf_tree_and_the_pinocchio_engine_against_numpy():
    from extras import require

    pin = require("pinocchio")
    from pathlib import Path

    from fosmc.models.pinocchio_model import PinocchioModel

    urdf = Path(__file__).resolve().parents[1] / "examples" / "arm6" / "arm6.urdf"
    u = Uncertainty(viscous=(0.3,), coulomb=(0.1,), coulomb_smoothing=(0.05,))
    rng = np.random.default_rng(5)
    for dynamics in ("compiled", "engine"):
        model = PinocchioModel.from_urdf(urdf, dynamics=dynamics).perturbed(u)
        m, d = model.pin_model, model.pin_model.createData()
        for v in _velocities(rng, 6, 12):
            q = rng.normal(size=6)
            exact = pin.nonLinearEffects(m, d, model.configuration(q), v) + _smooth_friction(
                v, np.full(6, 0.3), np.full(6, 0.1), np.full(6, 0.05))
            np.testing.assert_allclose(model.bias(q, v), exact, rtol=0, atol=1e-12 * (1 + np.abs(exact).max()))


def test_a_mujoco_plant_refuses_the_smooth_coulomb_model_by_name():
    from extras import require

    require("mujoco")
    from pathlib import Path

    from fosmc.build import build_scenario
    from fosmc.config import load_config

    cfg = load_config(str(Path(__file__).resolve().parents[1] / "examples" / "arm6" / "config.toml"),
                      {"uncertainty.coulomb": 0.1, "uncertainty.coulomb_smoothing": 0.05})
    with pytest.raises(ConfigError, match=r"uncertainty.coulomb_smoothing > 0 on a MuJoCo plant"):
        build_scenario(cfg)


def test_smooth_coulomb_runs_are_the_same_in_both_engines():
    from fosmc.build import run
    from fosmc.config import load_config

    cfg = load_config("paper", {"uncertainty.coulomb": [2.0, 1.0], "uncertainty.coulomb_smoothing": [0.05, 0.1],
                                "sim.t_final": 0.3})
    a, b = run(cfg, engine="compiled"), run(cfg, engine="python")
    for name in ("q", "dq", "tau"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    sign = run(load_config("paper", {"uncertainty.coulomb": [2.0, 1.0], "sim.t_final": 0.3}))
    assert not np.array_equal(a.q, sign.q)  # the model is in the plant
