"""The two-link arm: physics identities, and the compiled kernels against numpy."""

import numpy as np
import pytest

from fosmc.errors import ConfigError
from fosmc.models import TwoLinkArm, forward_dynamics, inverse_dynamics
from fosmc.plants import CompiledPlant, RK4Plant

RNG = np.random.default_rng(1)
STATES = [(RNG.uniform(-np.pi, np.pi, 2), RNG.uniform(-3, 3, 2)) for _ in range(50)]
ARMS = [TwoLinkArm(), TwoLinkArm((0.9, 2.7)), TwoLinkArm(m11="printed"), TwoLinkArm((2.0, 0.3), r1=0.2, J1=0.1, J2=0.05)]


def dM_dq(arm, q, eps=1e-6):
    out = []
    for k in range(2):
        dq = np.zeros(2)
        dq[k] = eps
        out.append((arm.mass_matrix(q + dq) - arm.mass_matrix(q - dq)) / (2 * eps))
    return out


@pytest.mark.parametrize("arm", ARMS)
def test_mass_matrix_symmetric_positive_definite(arm):
    for q, _ in STATES:
        M = arm.mass_matrix(q)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0


@pytest.mark.parametrize("arm", ARMS)
def test_mdot_minus_2c_is_skew_symmetric(arm):
    for q, dq in STATES:
        d = dM_dq(arm, q)
        Mdot = d[0] * dq[0] + d[1] * dq[1]
        S = Mdot - 2 * arm.coriolis_matrix(q, dq)
        np.testing.assert_allclose(S, -S.T, atol=1e-7)


@pytest.mark.parametrize("arm", ARMS[:2])
def test_coriolis_matrix_from_christoffel_symbols(arm):
    """C_ij = sum_k 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) dq_k, from finite differences of M."""
    for q, dq in STATES:
        d = dM_dq(arm, q)
        C = np.zeros((2, 2))
        for i in range(2):
            for j in range(2):
                for k in range(2):
                    C[i, j] += 0.5 * (d[k][i, j] + d[j][i, k] - d[i][j, k]) * dq[k]
        np.testing.assert_allclose(arm.coriolis_matrix(q, dq), C, atol=1e-7)


@pytest.mark.parametrize("arm", ARMS)
def test_bias_is_c_qdot_plus_gravity_and_gravity_is_potential_gradient(arm):
    m1, m2 = arm.masses
    for q, dq in STATES:
        np.testing.assert_allclose(arm.bias(q, dq), arm.coriolis_matrix(q, dq) @ dq + arm.gravity(q), atol=1e-12)
        # potential energy, y measured up, angles from the horizontal
        def V(qq):
            y1 = arm.r1 * np.sin(qq[0])
            y2 = arm.l1 * np.sin(qq[0]) + arm.r2 * np.sin(qq[0] + qq[1])
            return arm.g * (m1 * y1 + m2 * y2)
        eps = 1e-6
        grad = [(V(q + e) - V(q - e)) / (2 * eps) for e in np.eye(2) * eps]
        np.testing.assert_allclose(arm.gravity(q), grad, atol=1e-7)


def test_printed_m11_variant_differs_by_the_typo_term():
    a, b = TwoLinkArm(), TwoLinkArm(m11="printed")
    m1, m2 = a.masses
    diff = m1 * (a.r1**2 + a.l1**2) - m2 * (a.l1**2 + a.r2**2)
    for q, _ in STATES[:5]:
        D = b.mass_matrix(q) - a.mass_matrix(q)
        np.testing.assert_allclose(D, [[diff, 0], [0, 0]], atol=1e-12)


@pytest.mark.parametrize("arm", ARMS)
def test_forward_and_inverse_dynamics_invert_each_other(arm):
    for q, dq in STATES:
        ddq = RNG.normal(size=2)
        tau = inverse_dynamics(arm, q, dq, ddq)
        np.testing.assert_allclose(forward_dynamics(arm, q, dq, tau), ddq, atol=1e-10)


def test_compiled_rk4_equals_numpy_rk4():
    arm = TwoLinkArm()
    fast, slow = CompiledPlant(arm), RK4Plant(arm)
    for q, dq in STATES:
        tau = RNG.normal(size=2) * 10
        td = RNG.normal(size=(3, 2))
        out_f = (np.empty(2), np.empty(2))
        out_s = (np.empty(2), np.empty(2))
        fast.step(q, dq, tau, td, 1e-3, *out_f)
        slow.step(q, dq, tau, td, 1e-3, *out_s)
        np.testing.assert_allclose(out_f[0], out_s[0], rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(out_f[1], out_s[1], rtol=1e-13, atol=1e-14)


def test_rk4_plant_matches_an_adaptive_ode_solver():
    from scipy.integrate import solve_ivp

    arm = TwoLinkArm()
    tau = np.array([12.0, -3.0])
    dist = lambda t: np.array([0.2 * np.sin(t) + 0.5 * np.sin(10 * t), 0.2 * np.cos(2 * t)])  # noqa: E731
    rhs = lambda t, x: np.concatenate([x[2:], forward_dynamics(arm, x[:2], x[2:], tau + dist(t))])  # noqa: E731
    x0 = np.array([0.5, 2.0, 0.0, 0.0])
    ref = solve_ivp(rhs, (0, 1.0), x0, rtol=1e-12, atol=1e-12).y[:, -1]
    plant = CompiledPlant(arm)
    h = 1e-3
    q, dq = x0[:2].copy(), x0[2:].copy()
    for k in range(1000):
        t = k * h
        td = np.array([dist(t), dist(t + h / 2), dist(t + h)])
        qn, dqn = np.empty(2), np.empty(2)
        plant.step(q, dq, tau, td, h, qn, dqn)
        q, dq = qn, dqn
    np.testing.assert_allclose(np.concatenate([q, dq]), ref, atol=1e-9)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"masses": (0.5, -1.0)}, r"masses\[1\] = -1.0 is out of range: must be > 0"),
    ({"J1": 0.0}, r"J1 = 0.0 is out of range"),
    ({"m11": "typo"}, r"m11 = 'typo' is not one of"),
])
def test_bad_model_parameters(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        TwoLinkArm(**kwargs)


def test_model_methods_check_shapes():
    from fosmc.errors import ShapeError

    with pytest.raises(ShapeError, match=r"q must have shape \(2,\) for a 2-joint model, got \(3,\)"):
        TwoLinkArm().mass_matrix(np.zeros(3))
    with pytest.raises(ShapeError, match=r"dq must have shape \(2,\)"):
        TwoLinkArm().bias(np.zeros(2), np.zeros(1))
