"""The semi-implicit discretisation (controller.discretization = "implicit"): each compiled
piece against an independent solution (scipy root finding, an enumerated QP, stepping copies
of the fractional operator), the whole law step against a numpy implementation written from
the equations of fosmc.controllers.implicit, and the closed-loop properties it is for."""

import itertools
import math

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import gamma

from fosmc.build import build_scenario, run
from fosmc.config import load_config
from fosmc.controllers import implicit_blocks as KI
from fosmc.errors import ConfigError, OptionError
from fosmc.fractional import kernels
from fosmc.fractional.operator import design
from fosmc.fractional.methods import METHODS

IMPLICIT = {"controller.discretization": "implicit"}


# --- the pieces ---------------------------------------------------------------------------------
@pytest.mark.parametrize("method", sorted(METHODS))
def test_integral_weight_is_the_affine_coefficient_of_the_newest_sample(method):
    op = design(0.99 if method != "oustaloup" else 0.7, 1e-3, 2.0, method=method, memory=0.02 if method == "gl-window" else None)
    w = op.integral_weight()
    rng = np.random.default_rng(1)
    state = op.init_state(3)
    for x in rng.standard_normal((50, 3)):
        op.step(state, x)
        a, b = state.copy(), state.copy()
        xa, xb = rng.standard_normal(3), rng.standard_normal(3)
        np.testing.assert_allclose(op.step(a, xa)[0] - op.step(b, xb)[0], w * (xa - xb), rtol=1e-9, atol=1e-13)
    if method in ("soe", "pi-direct"):  # product integration: the trapezoid's newest weight
        assert w == pytest.approx(1e-3 ** 0.01 / gamma(3 - 0.99), rel=1e-12)


@pytest.mark.parametrize("method", sorted(METHODS))
def test_next_integral_is_the_next_step_with_the_sample_repeated(method):
    op = design(0.9, 1e-3, 1.0, method=method, memory=0.02 if method == "gl-window" else None)
    rng = np.random.default_rng(2)
    state = op.init_state(2)
    scratch, out, tmp = np.zeros_like(state), np.zeros(2), np.zeros(2)
    for x in rng.standard_normal((40, 2)):
        op.step(state, x)
        before = state.copy()
        kernels.next_integral(op.code, op.params, state, scratch, x, out, tmp)
        np.testing.assert_array_equal(state, before)  # the history is not advanced
        np.testing.assert_allclose(out, op.step(state.copy(), x)[0], rtol=1e-12, atol=1e-15)


def _reaching_reference(r, hk, hs4, hs5, g1, g2):
    rho = abs(r) - hk
    if rho <= 0:
        return 0.0, (r / hk if hk > 0 else 0.0)
    x = brentq(lambda x: x + hs4 * x**g1 + hs5 * x**g2 - rho, 0.0, rho, xtol=1e-300, rtol=1e-15, maxiter=500)
    return math.copysign(x, r), math.copysign(1.0, r)


def test_reaching_solves_the_backward_euler_inclusion():
    """Runs of samples with one law's gains each (the tangent of the gamma1 = 1/2 path is kept
    across a run, as in the law): slowly drifting samples, jumps, sign changes, both regimes."""
    rng = np.random.default_rng(3)
    n_proj = n_calls = n_moves = n_half = 0
    for _ in range(60):
        h = 10 ** rng.uniform(-5, -2)
        s4, s5 = 10 ** rng.uniform(-1, 2), rng.choice([0.0, 10 ** rng.uniform(-1, 3)])
        # the paper's gamma1 = 1/2 (with R-B's linear term) has its own code path
        g1 = rng.choice([0.5, 0.5, rng.uniform(0.2, 0.95)])
        g2 = rng.choice([1.0, 1.1, rng.uniform(1.0, 2.0), rng.uniform(2.0, 3.5)])
        tangent = np.zeros((3, 1))
        r = 10 ** rng.uniform(-9, 3)
        for _ in range(60):
            r = r * (1.0 + rng.choice([1e-4, 1e-2, 0.3]) * rng.standard_normal())  # drifts and jumps
            if rng.uniform() < 0.05:
                r = rng.choice([-1, 1]) * 10 ** rng.uniform(-9, 3)
            hk = rng.choice([0.0, 0.0, 10 ** rng.uniform(-8, 1)])
            before = tangent[0, 0]
            s_next, zeta = KI.reaching(r, hk, h * s4, h * s5, g1, g2, tangent, 0)
            ref_s, ref_zeta = _reaching_reference(r, hk, h * s4, h * s5, g1, g2)
            assert s_next == pytest.approx(ref_s, rel=1.05e-8, abs=1e-300)  # the documented tolerance 1e-8
            assert zeta == pytest.approx(ref_zeta, rel=1e-12)
            # the inclusion itself: s* = r - h (sigma4 s*^[g1] + sigma5 s*^[g2]) - hK zeta, |zeta| <= 1
            lhs = s_next + h * s4 * np.sign(s_next) * abs(s_next) ** g1 + h * s5 * np.sign(s_next) * abs(s_next) ** g2
            assert lhs + hk * zeta == pytest.approx(r, rel=2e-8, abs=1e-14 * abs(r))
            assert abs(zeta) <= 1.0
            n_calls += 1
            n_proj += s_next == 0.0
            if g1 == 0.5 and g2 <= 3.0 and s_next != 0.0 and s5 > 0.0 and g2 != 1.0:
                n_half += 1
                n_moves += tangent[0, 0] != before
    assert 100 < n_proj < n_calls - 100  # both regimes were exercised
    assert 0.05 * n_half < n_moves < 0.8 * n_half  # the kept tangent served many samples, and moved


def test_reaching_keeps_the_tangent_of_the_last_power():
    """gamma1 = 1/2: the kept row is (x_t, x_t^(g2-1), x_t^(g2-2)) of a point reaching evaluated,
    and a slowly drifting sample needs no new power for a while."""
    h, s4, s5, g2 = 1e-3, 10.0, 100.0, 1.1
    tangent = np.zeros((3, 1))
    points = set()
    for r in 2e-3 * (1.0 + 1e-3 * np.arange(200)):
        s_next, _ = KI.reaching(r, 0.0, h * s4, h * s5, 0.5, g2, tangent, 0)
        xt, vt, wt = tangent[:, 0]
        assert vt == pytest.approx(xt ** (g2 - 1.0), rel=1e-14)
        assert wt == pytest.approx(xt ** (g2 - 2.0), rel=1e-14)
        points.add(xt)
    assert 2 <= len(points) < 40  # it moved with the root (22 % over the run), not at every sample


def _box_qp_reference(M0, tau_u, lo, hi):
    """min ||M0^-1 (tau - tau_u)||^2 over the box, by trying every active set (3^n)."""
    n = len(tau_u)
    Minv = np.linalg.inv(M0)
    H = Minv @ Minv
    best, arg = np.inf, None
    for sides in itertools.product((-1, 0, 1), repeat=n):
        fixed = np.array([s != 0 for s in sides])
        d = np.zeros(n)
        for i, s in enumerate(sides):
            if s:
                d[i] = (hi[i] if s > 0 else lo[i]) - tau_u[i]
        free = ~fixed
        if free.any():
            d[free] = np.linalg.solve(H[np.ix_(free, free)], -H[np.ix_(free, fixed)] @ d[fixed])
        tau = tau_u + d
        if np.all(tau >= lo - 1e-9) and np.all(tau <= hi + 1e-9):
            f = d @ H @ d
            if f < best:
                best, arg = f, tau
    return arg, best, H


@pytest.mark.parametrize("n", [2, 3, 4])
def test_box_projection_is_the_exact_acceleration_metric_qp(n):
    rng = np.random.default_rng(10 + n)
    changed = 0
    for _ in range(300):
        A = rng.standard_normal((n, n))
        M0 = A @ A.T + 0.05 * np.eye(n)
        if rng.uniform() < 0.5:  # strongly coupled, as the paper's arm (M12 close to M22)
            M0 = M0 + 3.0 * np.outer(np.ones(n), np.ones(n))
        lim = rng.uniform(5, 50, n)
        centre = rng.uniform(-0.5, 0.5, n) * lim
        lo, hi = -lim + np.maximum(centre, 0), lim + np.minimum(centre, 0)  # a box around 0, not symmetric
        tau_u = rng.standard_normal(n) * rng.choice([0.3, 1.0, 3.0]) * lim
        w = np.zeros((KI.MATRICES + 3 * n, n))
        w[KI.TAU_U], w[KI.LO], w[KI.HI] = tau_u, lo, hi
        tau, sat = np.zeros(n), np.zeros(n)
        boxed = KI.project_box(M0, n, KI.ACCELERATION, w, tau, sat)
        ref, f_ref, H = _box_qp_reference(M0, tau_u, lo, hi)
        assert np.all(tau >= lo) and np.all(tau <= hi)
        f = (tau - tau_u) @ H @ (tau - tau_u)
        assert f <= f_ref * (1 + 1e-9) + 1e-12
        np.testing.assert_allclose(tau, ref, rtol=1e-7, atol=1e-7 * lim.max())
        inside = np.all((tau_u >= lo) & (tau_u <= hi))
        assert boxed == (not inside)
        np.testing.assert_array_equal(sat, (tau == lo) | (tau == hi))
        changed += boxed
        # per-joint clipping is the other option
        boxed_c = KI.project_box(M0, n, KI.CLIP, w, tau, sat)
        np.testing.assert_array_equal(tau, np.clip(tau_u, lo, hi))
        assert boxed_c == boxed
    assert changed > 100


def test_governor_steers_the_offset_to_zero_within_its_limits():
    A, V, h = 1.0, 0.8, 1e-3
    for e0, v0 in [(3.0, 0.0), (-10.0, 0.5), (0.2, -0.3), (1e-5, 0.0), (0.0, 0.0)]:
        gov = np.zeros((2, 1))
        z = np.zeros(1)
        qr, dqr, ddqr = np.zeros(1), np.zeros(1), np.zeros(1)
        es, vs, us = [], [], []
        for k in range(40000):
            KI.governed_reference(A, V, h, k == 0, gov, np.array([e0]), np.array([v0]), z, z, z, qr, dqr, ddqr)
            es.append(qr[0]), vs.append(dqr[0]), us.append(ddqr[0])
        es, vs, us = map(np.array, (es, vs, us))
        assert np.all(np.abs(us) <= A)
        assert np.all(np.abs(vs[int(2 * (abs(v0) + V) / (A * h)):]) <= V + 1e-12)
        # lands exactly on 0 (no exponential tail) within the time of a trapezoid move at half authority
        done = np.nonzero(es == 0.0)[0]
        if e0 or v0:
            assert done.size and np.all(es[done[0]:] == 0.0)
            assert done[0] * h <= abs(e0) / V + 3 * V / A + 2 * abs(v0) / A + 0.5
            if e0 and not v0:  # no overshoot
                assert np.all(np.sign(es[es != 0]) == np.sign(e0))
    # A = 0: the reference passes through
    gov = np.zeros((2, 2))
    qd, dqd, ddqd = np.array([1.0, 2.0]), np.array([3.0, 4.0]), np.array([5.0, 6.0])
    KI.governed_reference(0.0, V, h, True, gov, np.zeros(2), np.zeros(2), qd, dqd, ddqd, qr := np.zeros(2),
                          dqr := np.zeros(2), ddqr := np.zeros(2))
    np.testing.assert_array_equal(np.r_[qr, dqr, ddqr], np.r_[qd, dqd, ddqd])


# --- the law step against numpy ------------------------------------------------------------------
def _sig(x, a):
    return np.sign(x) * np.abs(x) ** a


class NumpyImplicitLaw:
    """The implicit AFoIFxTSM step written from the docstring of fosmc.controllers.implicit,
    with the Python API of the fractional operator, scipy's brentq and the enumerated QP."""

    def __init__(self, ctrl, adaptive=True):
        self.c, self.g, self.d = ctrl, ctrl.gains, ctrl.discretization
        self.op, n = ctrl.operator, ctrl.n
        self.h = ctrl.control_dt
        self.cI = self.op.integral_weight()
        self.hist = self.op.init_state(n)
        self.z, self.gp = np.zeros((2, n)), np.zeros((2, n))
        self.xi = np.array(ctrl.adaptation.xi0, float) if adaptive else ctrl.bounds.values()
        self.eta = ctrl.adaptation.rates() if adaptive else np.zeros(3)
        self.adaptive = adaptive
        self.sat, self.tau_prev = np.zeros(n, bool), np.zeros(n)
        self.gov = None
        self.k = 0

    def step(self, q, dq, qd, dqd, ddqd):
        g, d, h, n = self.g, self.d, self.h, self.c.n
        M0, b0 = np.zeros((n, n)), np.zeros(n)
        self.c.nominal.mass_and_bias(q, dq, M0, b0)
        qr, dqr, ddqr = self.governed(q, dq, qd, dqd, ddqd)
        e1, de1 = q - qr, dq - dqr
        e2 = de1 + g.mu1 * _sig(e1, g.mu11) + g.mu2 * _sig(e1, g.mu22)
        with np.errstate(divide="ignore", invalid="ignore"):
            P = np.where(e1 == 0, 0.0, (g.mu1 * g.mu11 * np.abs(e1) ** (g.mu11 - 1)
                                        + g.mu2 * g.mu22 * np.abs(e1) ** (g.mu22 - 1)) * de1)
        I_k = self.op.step(self.hist, e2)[0]
        I_hat = self.op.step(self.hist.copy(), e2)[0]
        T = d.startup_time if d.startup == "ramp" else 0.0
        s3 = g.sigma3 * (min(1.0, self.k * h / T) if T else 1.0)
        s3n = g.sigma3 * (min(1.0, (self.k + 1) * h / T) if T else 1.0)
        g1, g2 = _sig(e2, g.alpha1), _sig(e2, g.alpha2)
        if self.k > 0:
            grow = ~(self.sat & d.anti_windup)
            self.z[0] += np.where(grow, 0.5 * h * (self.gp[0] + g1), 0.0)
            self.z[1] += np.where(grow, 0.5 * h * (self.gp[1] + g2), 0.0)
        self.gp = np.array([g1, g2])
        s = e2 + g.sigma1 * self.z[0] + g.sigma2 * self.z[1] + s3 * I_k
        Kh = self.xi[0] + self.xi[1] * np.linalg.norm(q) + self.xi[2] * np.linalg.norm(dq) ** 2
        s_next = np.array([_reaching_reference(si, h * Kh, h * g.sigma4, h * g.sigma5, g.gamma1, g.gamma2)[0]
                           for si in s])
        delta = -((s - s_next) + h * (g.sigma1 * g1 + g.sigma2 * g2) + s3n * I_hat - s3 * I_k) / (1 + s3n * self.cI)
        a = delta / h + ddqr - P
        tau, xi_used = self.finish(M0, b0, a, q, dq, s, Kh)
        self.k += 1
        return tau, s, e2, xi_used

    def governed(self, q, dq, qd, dqd, ddqd):
        d, h = self.d, self.h
        A, V = d.governor_acceleration, d.governor_velocity
        if not A > 0:
            return qd, dqd, ddqd
        if self.gov is None:
            self.gov = [q - qd, dq - dqd]
        e, v = self.gov
        vt = -np.sign(e) * np.minimum(np.minimum(V, np.sqrt(A * np.abs(e))), np.abs(e) / h)
        u = np.clip((vt - v) / h, -A, A)
        lands = (np.abs(e) / h <= np.minimum(V, np.sqrt(A * np.abs(e)))) & (np.abs(vt - v) <= A * h)
        v2 = np.where(lands, 0.0, v + h * u)
        self.gov = [np.where(lands, 0.0, e + h * v2), v2]
        return qd + e, dqd + v, ddqd + u

    def finish(self, M0, b0, a, q, dq, s, Kh):
        d, h = self.d, self.h
        tau_u = b0 + M0 @ a
        lo, hi = -self.c.torque_limit, self.c.torque_limit.copy()
        if self.c.rate_limit < np.inf:
            lo, hi = np.maximum(lo, self.tau_prev - self.c.rate_limit * h), np.minimum(hi, self.tau_prev
                                                                                         + self.c.rate_limit * h)
        inside = np.all((tau_u >= lo) & (tau_u <= hi))
        if inside:
            tau = tau_u
        elif d.box_projection == "clip":
            tau = np.clip(tau_u, lo, hi)
        else:
            tau = _box_qp_reference(M0, tau_u, lo, hi)[0]
        self.sat = ~inside & ((np.abs(tau - lo) < 1e-9 * (1 + abs(lo))) | (np.abs(tau - hi) < 1e-9 * (1 + abs(hi))))
        self.tau_prev = tau
        xi_used = self.xi.copy()
        if self.adaptive and not (d.anti_windup and not inside):
            ns = np.linalg.norm(s)
            if np.any(np.abs(s) > h * Kh) and ns > d.adapt_dead_zone:  # else: the dead zone, xi frozen
                phi = np.array([1.0, np.linalg.norm(q), np.linalg.norm(dq) ** 2])
                x = (self.xi + h * self.eta * phi * ns) / (1 + h * d.adapt_leakage)
                self.xi = np.minimum(np.maximum(x, 0.0), np.array(d.xi_max))
        return tau, xi_used


class NumpyImplicitRB(NumpyImplicitLaw):
    """The implicit AFTFOSMC (R-B) step from the docstring of implicit_aftfosmc_step."""

    def step(self, q, dq, qd, dqd, ddqd):
        g, d, h, n = self.g, self.d, self.h, self.c.n
        M0, b0 = np.zeros((n, n)), np.zeros(n)
        self.c.nominal.mass_and_bias(q, dq, M0, b0)
        qr, dqr, ddqr = self.governed(q, dq, qd, dqd, ddqd)
        y = _sig(q - qr, g.gamma)
        I_k = self.op.step(self.hist, y)[0]
        I_hat = self.op.step(self.hist.copy(), y)[0]
        T = d.startup_time if d.startup == "ramp" else 0.0
        lk = g.lam * (min(1.0, self.k * h / T) if T else 1.0)
        lkn = g.lam * (min(1.0, (self.k + 1) * h / T) if T else 1.0)
        s = dq - dqr + lk * I_k
        Kh = self.xi[0] + self.xi[1] * np.linalg.norm(q) + self.xi[2] * np.linalg.norm(dq) ** 2
        s_next = np.array([_reaching_reference(si, h * Kh, h * g.k2, h * g.k1, g.rho, 1.0)[0] for si in s])
        a = ddqr - ((s - s_next) + lkn * I_hat - lk * I_k) / h
        tau, xi_used = self.finish(M0, b0, a, q, dq, s, Kh)
        self.k += 1
        return tau, s, np.full(n, np.nan), xi_used


CASES = {
    "box": {"actuator.torque_limit": 40.0, "controller.eta1": 5.0, "controller.eta2": 1.0},
    "clip-leak-zone": {"actuator.torque_limit": [45.0, 30.0], "controller.box_projection": "clip",
                       "controller.adapt_leakage": 0.5, "controller.adapt_dead_zone": 0.02, "controller.eta1": 20.0,
                       "controller.xi_max": [0.3, 1.0, 1.0]},
    "governor-ramp-rate": {"actuator.torque_limit": 40.0, "actuator.rate_limit": 2e4,
                           "controller.governor_acceleration": 2.0, "controller.startup": "ramp",
                           "controller.startup_time": 0.02, "controller.eta1": 2.0},
    "foifxtsm-gl": {"controller.kind": "foifxtsm", "controller.fractional_method": "gl", "controller.xi": [2.0, 0.5, 0.1]},
    "aftfosmc-box": {"controller.kind": "aftfosmc", "actuator.torque_limit": 40.0, "controller.eta1": 5.0},
    "aftfosmc-governor-ramp": {"controller.kind": "aftfosmc", "actuator.torque_limit": [40.0, 35.0],
                               "controller.governor_acceleration": 2.0, "controller.startup": "ramp",
                               "controller.adapt_leakage": 0.2, "controller.box_projection": "clip"},
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_law_step_matches_numpy(case):
    over = {**IMPLICIT, "sim.control_dt": 1e-3, "sim.t_final": 1.0, **CASES[case]}
    sc = build_scenario(load_config("paper", over))
    ctrl = sc.controller
    ref = (NumpyImplicitRB if ctrl.kind == "aftfosmc" else NumpyImplicitLaw)(ctrl, adaptive=ctrl.adaptive)
    state = ctrl.init_state()
    rng = np.random.default_rng(4)
    h = ctrl.control_dt
    t = np.arange(400) * h
    qd, dqd, ddqd = sc.reference.evaluate(t)
    err = np.array([0.6, -1.2])[None, :] * np.exp(-15 * t)[:, None] * np.cos(7 * t)[:, None]
    q = qd + err + 1e-7 * rng.standard_normal(err.shape)
    dq = dqd + np.gradient(err, h, axis=0) + 1e-6 * rng.standard_normal(err.shape)
    saturated = 0
    for k in range(t.size):
        out = ctrl.step(state, q[k], dq[k], qd[k], dqd[k], ddqd[k])
        tau, s, e2, xi = ref.step(q[k], dq[k], qd[k], dqd[k], ddqd[k])
        np.testing.assert_allclose(out.s, s, rtol=1e-7, atol=1e-9, err_msg=f"s at step {k}")
        np.testing.assert_allclose(out.e2, e2, rtol=1e-9, atol=1e-12)  # NaN for R-B on both sides
        np.testing.assert_allclose(out.xi, xi, rtol=1e-9, atol=1e-12)
        # the reaching root's tolerance 1e-8 |s*| moves the acceleration by up to 1e-8 |s| / h
        M0, b0 = np.zeros((2, 2)), np.zeros(2)
        ctrl.nominal.mass_and_bias(q[k], dq[k], M0, b0)
        tol = 1e-6 + 2e-8 * np.abs(s).max() / h * np.abs(M0).sum(axis=1).max()
        np.testing.assert_allclose(out.tau, tau, rtol=1e-9, atol=tol, err_msg=f"tau at step {k}")
        saturated += bool(ref.sat.any())
    if "torque_limit" in str(CASES[case]):
        assert saturated > 0  # the box acted
        # ... and let go (the driven error does not follow a governed reference: saturated throughout)
        assert saturated < t.size or "governor" in case


# --- configs ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("over, key", [
    ({"controller.discretization": "semi"}, "controller.discretization"),
    ({**IMPLICIT, "controller.switching": "sat", "controller.boundary_layer": 0.1}, "controller.switching"),
    ({**IMPLICIT, "controller.caputo": True}, "controller.caputo"),
    ({"controller.startup": "soft"}, "controller.startup"),
    ({"controller.box_projection": "qp"}, "controller.box_projection"),
    ({"controller.adapt_leakage": -1.0}, "controller.adapt_leakage"),
    ({"controller.xi_max": [1.0, 0.0, 1.0]}, "controller.xi_max[1]"),
    ({"controller.startup_time": 0.0}, "controller.startup_time"),
    ({"controller.governor_velocity": 0.0}, "controller.governor_velocity"),
    ({"actuator.rate_limit": 0.0}, "actuator.rate_limit"),
    ({"actuator.rate_limit": -5.0}, "actuator.rate_limit"),
    ({"actuator.torque_limit": 0.0}, "actuator.torque_limit"),
    ({"actuator.torque_limit": -3.0}, "actuator.torque_limit"),
    ({"sensor.delay": -1}, "sensor.delay"),
    ({"sensor.delay": 1.5}, "sensor.delay"),
    ({"sensor.q_resolution": -1e-4}, "sensor.q_resolution"),
    ({"sensor.velocity": "kalman"}, "sensor.velocity"),
    ({"sensor.velocity": "none"}, "estimator.kind"),
    ({"sensor.velocity": "none", "sensor.noise_dq": 0.1}, "sensor.noise_dq"),
    ({"sensor.velocity_cutoff": 50.0}, "sensor.velocity_cutoff"),
    ({"sensor.velocity": "difference", "sensor.velocity_cutoff": 0.0}, "sensor.velocity_cutoff"),
    ({"sensor.velocity": "difference", "sensor.noise_dq": 0.1}, "sensor.noise_dq"),
    ({"sim.noise_q": 1e-4, "sensor.noise_q": 2e-4}, "sensor.noise_q"),
    ({"sim.control_dt": 1.5e-4}, "sim.control_dt"),
])
def test_bad_realism_keys_are_named(over, key):
    with pytest.raises((ConfigError, OptionError), match=key.replace("[", r"\[").replace("]", r"\]")):
        build_scenario(load_config("paper", {"sim.t_final": 0.01, **over}))


# --- the closed loop ------------------------------------------------------------------------------
def _rms(r):
    return np.sqrt(np.mean(r.e1**2, axis=0))


def test_implicit_at_the_paper_step_is_the_explicit_law_within_a_percent():
    explicit = run(load_config("paper"))
    implicit = run(load_config("paper", IMPLICIT))
    np.testing.assert_allclose(_rms(implicit), _rms(explicit), rtol=0.01)
    assert np.max(np.abs(implicit.e1[implicit.t >= 5])) <= 1e-4
    # the first sample no longer fires the full zero-history kick of the explicit law
    assert np.all(np.abs(implicit.tau[0]) < 0.6 * np.abs(explicit.tau[0]))


@pytest.mark.parametrize("h", [1e-3, 2e-3, 5e-3])
def test_implicit_converges_at_control_periods_where_the_explicit_law_diverges(h):
    ref = _rms(run(load_config("paper", {**IMPLICIT, "sim.t_final": 6.0})))
    r = run(load_config("paper", {**IMPLICIT, "sim.control_dt": h, "sim.t_final": 6.0}))
    assert r.info.status == "ok"
    np.testing.assert_allclose(_rms(r), ref, rtol=0.1)


@pytest.mark.parametrize("F", [0.55, 2.0])
def test_implicit_converges_on_a_plant_much_lighter_or_heavier_than_its_model(F):
    over = {**IMPLICIT, "sim.control_dt": 1e-3, "sim.t_final": 6.0, "controller.nominal_masses": [0.5, 1.5],
            "plant.masses": [0.5 * F, 1.5 * F], "plant.J1": 5.0 * F, "plant.J2": 5.0 * F}
    r = run(load_config("paper", over))
    assert np.max(np.abs(r.e1[r.t >= 5])) <= 1e-3


def test_torque_box_rate_limit_and_anti_windup_in_both_engines():
    over = {**IMPLICIT, "sim.control_dt": 1e-3, "sim.t_final": 6.0, "actuator.torque_limit": [40.0, 30.0],
            "actuator.rate_limit": 2000.0, "initial.q0": [1.65, 0.75], "controller.governor_acceleration": 1.0}
    a = run(load_config("paper", over), engine="compiled")
    b = run(load_config("paper", over), engine="python")
    np.testing.assert_array_equal(a.tau, b.tau)
    assert np.all(np.abs(a.tau) <= np.array([40.0, 30.0]))
    assert np.max(np.abs(np.diff(np.vstack([np.zeros(2), a.tau]), axis=0))) <= 2000.0 * 1e-3 * (1 + 1e-12)
    assert np.max(np.abs(a.e1[a.t >= 5.0])) <= 1e-3


def test_large_initial_errors_converge_without_a_limit_and_with_the_governor_under_one():
    for d in ([3.0, -3.0], [-10.0, 10.0]):
        q0 = [0.65 + d[0], 1.75 + d[1]]
        free = run(load_config("paper", {**IMPLICIT, "sim.control_dt": 1e-3, "sim.t_final": 5.0, "initial.q0": q0}))
        assert np.max(np.abs(free.e1[-1])) <= 1e-3
        boxed = run(load_config("paper", {**IMPLICIT, "sim.control_dt": 1e-3, "sim.t_final": 20.0, "initial.q0": q0,
                                          "actuator.torque_limit": 40.0, "controller.governor_acceleration": 1.0}))
        late = boxed.t >= (10.0 if abs(d[0]) == 3 else 15.0)
        assert np.max(np.abs(boxed.e1[late])) <= 1e-3
        overshoot = np.max(-np.sign(boxed.e1[0]) * boxed.e1, axis=0)
        assert np.all(overshoot <= 0.1)


def test_sign_switching_does_not_chatter():
    from fosmc.metrics import chattering_index

    over = {"sim.control_dt": 1e-3, "controller.eta1": 20.0, "controller.eta2": 20.0, "controller.eta3": 20.0}
    implicit = run(load_config("paper", {**IMPLICIT, **over}))
    explicit = run(load_config("paper", {**over, "sim.control_dt": 1e-4}))
    ci, ce = chattering_index(implicit.t, implicit.tau, 1.0), chattering_index(explicit.t, explicit.tau, 1.0)
    assert np.all(ci <= ce / 100)
    assert np.all(ci <= 100.0)
