"""The classic baselines (ctc, smc, sta explicit and implicit, ntsm, the adaptive asmc and asta)
and the fixed-time law without its fractional term (fxtsm): each against an independent numpy implementation of its
equation over a whole closed-loop run, compiled = Python = real-time, gain errors, and the
documented defaults converging on the paper's arm and on the hardware config."""

import math
import warnings

import numpy as np
import pytest

from fosmc.build import build_scenario, run
from fosmc.config import load_config
from fosmc.errors import ConfigError, ConfigWarning
from fosmc.realtime import RealTimeController
from fosmc.result import SIGNALS

IMPLICIT_STA = {"controller.kind": "sta", "controller.discretization": "implicit", "actuator.torque_limit": 40.0}
CASES = {
    "ctc": {"controller.kind": "ctc"},
    # PID under a box small enough to clip: the integral is frozen on the clipped joint
    "ctc-pid": {"controller.kind": "ctc", "controller.ctc_ki": 2e4, "actuator.torque_limit": 40.0},
    "smc": {"controller.kind": "smc"},
    "smc-sign": {"controller.kind": "smc", "controller.smc_phi": 0.0},
    "sta": {"controller.kind": "sta"},
    "sta-implicit": IMPLICIT_STA,
    "ntsm": {"controller.kind": "ntsm", "controller.ntsm_p": 7.0, "controller.ntsm_q": 5.0},
    "fxtsm": {"controller.kind": "fxtsm"},
    "asmc": {"controller.kind": "asmc", "actuator.torque_limit": 40.0},
    "asmc-sign": {"controller.kind": "asmc", "controller.asmc_phi": 0.0},
    "asta": {"controller.kind": "asta"},
    "asta-implicit": {"controller.kind": "asta", "controller.discretization": "implicit", "actuator.torque_limit": 40.0},
}
BOXED = ("sta-implicit", "asmc", "asta-implicit", "ctc-pid")  # where the law's own clipping must have acted


def _sig(x, a):
    return np.sign(x) * np.abs(x) ** a


def _sat(s, phi):
    return np.clip(s / phi, -1.0, 1.0) if phi > 0 else np.sign(s)


def _implicit_twisting(r, c1, c2):
    """(s+, zeta) solving s+ + c1 |s+|^(1/2) sign(s+) + c2 zeta = r, zeta in Sgn(s+)."""
    inside = np.abs(r) <= c2
    zeta = np.where(inside, r / c2, np.sign(r))
    y = (-c1 + np.sqrt(c1**2 + 4 * np.maximum(np.abs(r) - c2, 0.0))) / 2  # |s+|^(1/2)
    return np.where(inside, 0.0, np.sign(r) * y * y), zeta


class NumpyLaw:
    """The laws' equations as their module docstrings state them, one sample at a time."""

    def __init__(self, ctrl):
        self.c, self.g, self.h = ctrl, ctrl.gains, ctrl.control_dt
        self.v = np.zeros(ctrl.n)
        self.limit = np.asarray(ctrl.torque_limit, dtype=float)
        self.k = ctrl.initial_gain().copy()  # the adaptive laws' gain (asmc k, asta alpha)
        self.integral = np.zeros(ctrl.n)  # ctc's running sum of h e

    def _box_and_adapt(self, tau_u, s, threshold, rate, zeta=None, beta=None):
        """The adaptive laws' tail: clip; where not clipped, v -= h beta zeta and the gain
        moves by rate (kept >= its floor); a clipped joint's gain may still fall."""
        tau = np.clip(tau_u, -self.limit, self.limit)
        free = tau == tau_u
        if zeta is not None:
            self.v = np.where(free, self.v - self.h * beta * zeta, self.v)
        step = self.h * rate * np.where(np.abs(s) > threshold, 1.0, -1.0)
        floor = self.g.k_min if self.c.kind == "asmc" else self.g.alpha_min
        self.k = np.where(free | (step <= 0), np.maximum(floor, self.k + step), self.k)
        return tau

    def step(self, q, dq, qd, dqd, ddqd):
        c, g, h = self.c, self.g, self.h
        n = c.n
        M0, b0 = np.zeros((n, n)), np.zeros(n)
        c.nominal.mass_and_bias(q, dq, M0, b0)
        e, de = q - qd, dq - dqd
        if c.kind == "ctc" and g.ki > 0:  # PID: I_k = I_(k-1) + h e_k, kept where the box clipped
            integral = self.integral + h * e
            tau_u = M0 @ (ddqd - g.kd * de - g.kp * e - g.ki * integral) + b0
            tau = np.clip(tau_u, -self.limit, self.limit)
            self.integral = np.where(tau == tau_u, integral, self.integral)
            return tau
        if c.kind == "ctc":
            a = ddqd - g.kd * de - g.kp * e
        elif c.kind == "smc":
            s = de + g.lam * e
            a = ddqd - g.lam * de - g.k * _sat(s, g.phi)
        elif c.kind == "ntsm":
            r = g.p / g.q
            s = e + _sig(de, r) / g.beta
            a = ddqd - g.beta * (g.q / g.p) * _sig(de, 2 - r) - g.k * _sat(s, g.phi)
        elif c.kind == "asmc":
            s = de + g.lam * e
            a = ddqd - g.lam * de - self.k * _sat(s, g.phi)
            return self._box_and_adapt(M0 @ a + b0, s, g.eps, g.gamma * np.abs(s))
        elif c.kind == "asta":
            s = de + g.lam * e
            beta = 2 * g.eps * self.k
            if c.implicit:
                s_next, zeta = _implicit_twisting(s + h * self.v, h * self.k, h * h * beta)
                a = ddqd - g.lam * de + (s_next - s) / h
            else:
                zeta = np.sign(s)
                a = ddqd - g.lam * de - self.k * _sig(s, 0.5) + self.v
            return self._box_and_adapt(M0 @ a + b0, s, g.mu, g.omega, zeta, beta)
        elif c.kind == "sta" and not c.implicit:
            s = de + g.lam * e
            a = ddqd - g.lam * de - g.k1 * _sig(s, 0.5) + self.v
            self.v = self.v - h * g.k2 * np.sign(s)
        else:  # implicit super-twisting: s+ + h k1 s+^[1/2] + h^2 k2 zeta = s + h v, zeta in Sgn(s+)
            s = de + g.lam * e
            s_next, zeta = _implicit_twisting(s + h * self.v, h * g.k1, h * h * g.k2)
            a = ddqd - g.lam * de + (s_next - s) / h
            tau_u = M0 @ a + b0
            tau = np.clip(tau_u, -self.limit, self.limit)
            self.v = np.where(tau == tau_u, self.v - h * g.k2 * zeta, self.v)
            return tau
        return M0 @ a + b0


@pytest.mark.parametrize("case", [c for c in CASES if c != "fxtsm"])
def test_law_matches_numpy_over_a_run(case):
    cfg = load_config("paper", {"sim.t_final": 1.0, **CASES[case]})
    sc = build_scenario(cfg)
    r = run(cfg)
    _, _, ddqd = sc.reference.evaluate(r.t)
    law = NumpyLaw(sc.controller)
    tau = np.array([law.step(r.q[k], r.dq[k], r.qd[k], r.dqd[k], ddqd[k]) for k in range(r.t.size)])
    scale = np.abs(tau).max()
    np.testing.assert_allclose(r.tau_cmd, tau, rtol=1e-10, atol=1e-10 * scale)
    if case in BOXED:
        assert np.any(np.abs(r.tau_cmd) >= 40.0 - 1e-12) and np.abs(r.tau_cmd).max() <= 40.0  # the box acted
    if "sta" in case:
        assert np.any(law.v != 0.0)
    if case.startswith("as"):  # the gain adapted, and xi logs it for both joints
        np.testing.assert_allclose(r.xi[-1, :2], law.k, rtol=1e-10)
        assert np.ptp(r.xi[:, 0]) > 1.0 and np.all(r.xi[:, 2] == 0.0)


def test_fxtsm_is_the_surface_without_its_fractional_term():
    """s = e2 + sigma1 int e2^[alpha1] + sigma2 int e2^[alpha2] (trapezoid), nothing else."""
    cfg = load_config("paper", {"sim.t_final": 1.0, "controller.kind": "fxtsm"})
    r = run(cfg)
    g = build_scenario(cfg).controller.gains
    h = cfg.sim.dt
    z = [np.concatenate([np.zeros((1, 2)), np.cumsum(0.5 * h * (f[1:] + f[:-1]), axis=0)])
         for f in (_sig(r.e2, g.alpha1), _sig(r.e2, g.alpha2))]
    np.testing.assert_allclose(r.s, r.e2 + g.sigma1 * z[0] + g.sigma2 * z[1], rtol=1e-9, atol=1e-12)
    e1 = r.q - r.qd
    np.testing.assert_allclose(r.e2, (r.dq - r.dqd) + g.mu1 * _sig(e1, g.mu11) + g.mu2 * _sig(e1, g.mu22),
                               rtol=1e-12, atol=1e-12)


def _closed_loop(rt, sc, cfg, steps):
    h = cfg.sim.dt
    q, dq = np.array(cfg.initial.q0), np.array(cfg.initial.dq0)
    td = sc.disturbance.evaluate(np.arange(2 * steps + 1) * (h / 2))
    limit = np.asarray(sc.controller.torque_limit if hasattr(sc.controller, "torque_limit") else np.inf)
    taus = []
    for k in range(steps):
        tau = rt.step(k * h, q, dq).copy()
        taus.append(tau)
        qn, dqn = np.empty(2), np.empty(2)
        sc.plant.step(q, dq, np.clip(tau, -limit, limit), td[2 * k : 2 * k + 3], h, qn, dqn)
        q, dq = qn, dqn
    return np.array(taus)


@pytest.mark.parametrize("case", sorted(CASES))
def test_compiled_python_and_realtime_agree(case):
    cfg = load_config("paper", {"sim.t_final": 0.2, **CASES[case]})
    a, b = run(cfg, engine="compiled"), run(cfg, engine="python")
    for name in SIGNALS:
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-12, atol=1e-12, err_msg=name)
    sc = build_scenario(cfg)
    kw = {"torque_limit": 40.0} if "actuator.torque_limit" in CASES[case] else {}
    taus = _closed_loop(RealTimeController(sc.controller, sc.reference, **kw), sc, cfg, 2000)
    np.testing.assert_allclose(taus, a.tau[:2000], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(("overrides", "match"), [
    ({"controller.kind": "ctc", "controller.ctc_kp": -1.0}, r"controller.ctc_kp = -1.0 is out of range: must satisfy 0.0 < kp"),
    ({"controller.kind": "ctc", "controller.ctc_kd": 0.0}, r"controller.ctc_kd = 0.0 is out of range"),
    ({"controller.kind": "smc", "controller.smc_phi": -0.1}, r"controller.smc_phi = -0.1 is out of range: must satisfy 0.0 <= phi"),
    ({"controller.kind": "smc", "controller.smc_lam": "10"}, r"controller.smc_lam = '10': expected a number"),
    ({"controller.kind": "sta", "controller.sta_k2": 0.0}, r"controller.sta_k2 = 0.0 is out of range"),
    ({"controller.kind": "sta", "controller.discretization": "trapezoid"}, r"controller.discretization = 'trapezoid' is out of range: must be one of \['explicit', 'implicit'\]"),
    ({"controller.kind": "ntsm", "controller.ntsm_p": 7.0}, r"controller.ntsm_p = 7.0 is out of range: must satisfy 1 < p/q < 2 \(q = 3.0\)"),
    ({"controller.kind": "ntsm", "controller.ntsm_k": -2.0}, r"controller.ntsm_k = -2.0 is out of range"),
    ({"controller.kind": "asmc", "controller.asmc_k0": 0.1}, r"controller.asmc_k0 = 0.1 is out of range: must satisfy k0 >= k_min \(k_min = 0.5\)"),
    ({"controller.kind": "asmc", "controller.asmc_eps": 0.0}, r"controller.asmc_eps = 0.0 is out of range"),
    ({"controller.kind": "asta", "controller.asta_omega": -1.0}, r"controller.asta_omega = -1.0 is out of range: must satisfy 0.0 < omega"),
    ({"controller.kind": "asta", "controller.asta_alpha0": 0.2}, r"controller.asta_alpha0 = 0.2 is out of range: must satisfy alpha0 >= alpha_min"),
    ({"controller.kind": "fxtsm", "controller.gamma2": 0.9}, r"controller.gamma2 = 0.9 is out of range: must satisfy 1.0 < gamma2"),
])
def test_gain_errors_name_the_key(overrides, match):
    with pytest.raises(ConfigError, match=match):
        build_scenario(load_config("paper", overrides))


@pytest.mark.parametrize("kind", ["ctc", "smc", "sta", "ntsm", "fxtsm", "asmc", "asta"])
@pytest.mark.parametrize(("name", "bound"), [("paper", 1e-3), ("hardware", 2e-3)])
def test_documented_defaults_converge(kind, name, bound):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)  # hardware's keys of the implicit AFoIFxTSM
        cfg = load_config(name, {"controller.kind": kind})
        r = run(cfg)
    late = r.t >= 5.0
    assert np.abs(r.e1[late]).max() <= bound
    if name == "hardware":
        assert np.abs(r.tau).max() <= 40.0
        if kind in ("sta", "asta"):
            assert build_scenario(cfg).controller.implicit  # hardware's discretization applies to sta


def test_fxtsm_reads_the_paper_keys_but_sigma3_and_beta():
    sc = build_scenario(load_config("paper", {"controller.kind": "fxtsm", "controller.sigma4": 7.0}))
    g = sc.controller.parameters()
    packed = list(g.values())[0]
    assert packed[2] == 0.0 and packed[10] == 7.0
    with pytest.warns(ConfigWarning, match=r"does not read controller.sigma3 = 2.0"):
        load_config("paper", {"controller.kind": "fxtsm", "controller.sigma3": 2.0})
    assert math.isfinite(sc.controller.t1_bound())


@pytest.mark.parametrize("case", ["ctc", "sta-implicit", "ntsm", "asta-implicit"])
def test_the_laws_drive_a_urdf_arm_in_mujoco(case):
    """The Python-driven path: arm3 as a MuJoCo plant with a Pinocchio nominal model; the law's
    torques equal the numpy equation at the logged states."""
    from extras import EXAMPLES, require

    require("pinocchio")
    require("mujoco")
    over = {k: v for k, v in CASES[case].items() if k != "actuator.torque_limit"}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)  # the example's AFoIFxTSM gains
        cfg = load_config(EXAMPLES / "arm3" / "config.toml", {"sim.t_final": 0.3, **over})
    sc = build_scenario(cfg)
    r = run(cfg)
    assert r.info.engine == "python" and np.all(np.isfinite(r.tau))
    _, _, ddqd = sc.reference.evaluate(r.t)
    law = NumpyLaw(sc.controller)
    k_every = max(1, round(sc.controller.control_dt / cfg.sim.dt))
    tau = np.array([law.step(r.q[k], r.dq[k], r.qd[k], r.dqd[k], ddqd[k]) for k in range(0, r.t.size, k_every)])
    np.testing.assert_allclose(r.tau_cmd[::k_every], tau, rtol=1e-10, atol=1e-10 * np.abs(tau).max())


def test_computed_torque_pid_removes_a_constant_disturbance_pd_leaves():
    """ki > 0 drives the steady error of a constant load to 0; PD keeps about M0^-1 d / kp."""
    over = {"controller.kind": "ctc", "sim.t_final": 4.0, "disturbance.kind": "constant", "disturbance.value": [20.0, 10.0],
            "reference.kind": "constant", "reference.value": [1.0, 1.5]}
    pd, pid = run(load_config("paper", over)), run(load_config("paper", over | {"controller.ctc_ki": 2e4}))
    late = pd.t >= 3.0
    assert np.abs(pd.e1[late]).min() > 1e-4  # PD: a steady offset (M0^-1 d / kp, about 2e-4 rad here)
    assert np.abs(pid.e1[late]).max() < 1e-6  # PID: gone
    zero = run(load_config("paper", over | {"controller.ctc_ki": 0.0}))
    np.testing.assert_array_equal(zero.tau, pd.tau)  # ki = 0 is PD, bit for bit
