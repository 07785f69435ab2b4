"""AFTFOSMC baseline, reconstruction R-B (the source paper was not available).

s_b = e1' + lam I^{1-alpha}[e1^[gamma]]
tau = -M0 [N + lam D^alpha[e1^[gamma]] + (xi1 + xi2 ||q|| + xi3 ||q'||^2) sign(s_b) + k2 s_b^[rho] + k1 s_b]
with the adaptive law (27) on s_b. Finite-time (not fixed-time) reaching: the linear term k1 s_b
takes the place of the proposed law's super-linear sigma5 s^[gamma2].

Config keys: ``controller.lam``, ``gamma``, ``alpha``, ``k1``, ``k2``, ``rho`` (and eta1..eta3,
xi0, the options). The defaults map the proposed method's gains, which is also how configs
written before these keys existed are read: when a key of its own is not given, the law reads
the proposed method's key in its place, lam <- mu1, gamma <- mu11, alpha <- beta, k1 <- sigma5,
k2 <- sigma4, rho <- gamma1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._lazy import lazy_module
from .gains import Adaptation, check_range
from .fractional_smc import FractionalSMC
from .implicit import GOVERNOR_RANGE, Discretization
from .options import ControllerOptions
from ..slots import field_slots, pack_fields

K = lazy_module("fosmc.controllers.blocks")
KI = lazy_module("fosmc.controllers.implicit_blocks")

OLD_NAMES = {"lam": "mu1", "gamma": "mu11", "alpha": "beta", "k1": "sigma5", "k2": "sigma4", "rho": "gamma1"}


@dataclass(frozen=True)
class AFTFOSMCGains:
    """Gains of R-B; defaults: the proposed method's mu1, mu11, beta, sigma5, sigma4, gamma1."""

    lam: float = 10.0
    gamma: float = 0.9
    alpha: float = 0.99
    k1: float = 100.0
    k2: float = 10.0
    rho: float = 0.5

    def __post_init__(self) -> None:
        check_range("lam", self.lam, 0.0)
        check_range("gamma", self.gamma, 0.0, 1.0)
        check_range("alpha", self.alpha, 0.0, 1.0)
        check_range("k1", self.k1, 0.0, low_closed=True)
        check_range("k2", self.k2, 0.0)
        check_range("rho", self.rho, 0.0, 1.0)

    def packed(self) -> np.ndarray:
        """The gains in field order (AFTFOSMCSlot)."""
        return pack_fields(self)


AFTFOSMCSlot = field_slots(AFTFOSMCGains)  # the kernels read g[AFTFOSMCSlot.LAM], ...


def aftfosmc_step(P, L, S, X):
    """One control step of R-B; gains in AFTFOSMCSlot. e2 does not exist for
    this law and is logged as NaN; the Z and G_PREV blocks are unused."""
    n = L[0]
    io = K.io(X, n)
    q, dq, qd, dqd, ddqd, M0, b0, tau, s_out = io.q, io.dq, io.qd, io.dqd, io.ddqd, io.M0, io.b0, io.tau, io.s
    e2_out, xi_out = io.e2, io.xi
    fb = K.fractional_smc_blocks(P, L, S)
    g, eta, h, sw_width, fp, adaptive = fb.gains, fb.eta, fb.h, fb.boundary_layer, fb.operator, fb.adaptive
    sw_code, caputo, code, fstate, fstate_c, xi = fb.switching, fb.caputo, fb.method, fb.frac, fb.frac_caputo, fb.xi
    x0, counter, work = fb.x0, fb.counter, fb.work
    G = AFTFOSMCSlot
    lam, gam, k2, rho_e, k1 = g[G.LAM], g[G.GAMMA], g[G.K2], g[G.RHO], g[G.K1]
    de1, y = work[K.DE1], work[K.E2]
    for i in range(n):
        de1[i] = dq[i] - dqd[i]
        y[i] = K.sig(q[i] - qd[i], gam)
    K.fractional_pair(code, fp, fstate, fstate_c, caputo, x0, counter, work, K.E2)
    frac_i, frac_d, w = work[K.FI], work[K.FD], work[K.W]
    rho, nq, ndq2 = K.robust_gain(xi, q, dq)
    for i in range(n):
        si = de1[i] + lam * frac_i[i]
        s_out[i] = si
        e2_out[i] = math.nan
        w[i] = lam * frac_d[i] - ddqd[i] + rho * K.switch(si, sw_code, sw_width) + k2 * K.sig(si, rho_e) + k1 * si
    K.finish(M0, b0, w, tau, adaptive, eta, h, xi, xi_out, s_out, nq, ndq2, counter)


def implicit_aftfosmc_step(P, L, S, X):
    """One sample of R-B discretised as the integral-surface law is with discretization =
    "implicit" (fosmc.controllers.implicit): the next s_b lands on the backward-Euler reaching
    law s_b' = -(k2 s_b^[rho] + k1 s_b + K zeta), with the prediction
    s_b,k+1 - s_b,k = h (a_k - qdd_r) + lam (I^ - I_k) (I^ the next integral of e1^[gamma] with
    that signal held: it changes at the velocity level, by O(h)); then the same box,
    anti-windup (xi frozen; R-B has no other integrator), adaptation and governor."""
    n = L[0]
    io = K.io(X, n)
    q, dq, qd, dqd, ddqd, M0, b0, tau, s_out = io.q, io.dq, io.qd, io.dqd, io.ddqd, io.M0, io.b0, io.tau, io.s
    e2_out, xi_out = io.e2, io.xi
    fb = K.fractional_smc_blocks(P, L, S)
    g, eta, h, fp, adaptive, code, fstate = fb.gains, fb.eta, fb.h, fb.operator, fb.adaptive, fb.method, fb.frac
    xi, counter, work = fb.xi, fb.counter, fb.work
    ib = KI.implicit_blocks(P, L, S)
    ip, limits, gov, saturated, tau_prev = ib.params, ib.limits, ib.governor, ib.saturated, ib.tau_prev
    probe, iw = ib.probe, ib.work
    G = AFTFOSMCSlot
    lam, gam, k2, rho_e, k1 = g[G.LAM], g[G.GAMMA], g[G.K2], g[G.RHO], g[G.K1]
    k = counter[0]
    qr, dqr, ddqr = iw[KI.QR], iw[KI.DQR], iw[KI.DDQR]
    KI.governed_reference(ip[KI.GOV_A], ip[KI.GOV_V], h, k == 0.0, gov, q, dq, qd, dqd, ddqd, qr, dqr, ddqr)
    de1, y = work[K.DE1], work[K.E2]
    for i in range(n):
        de1[i] = dq[i] - dqr[i]
        y[i] = K.sig(q[i] - qr[i], gam)
    K.frac_step(code, fp, fstate, y, work[K.FI], work[K.FD])
    ihat = iw[KI.IHAT]
    KI.next_integral(code, fp, fstate, probe, y, ihat, work[K.TMP])
    lk, lkn = KI.sigma_ramp(lam, ip[KI.RAMP], k, h)
    frac_i, acc = work[K.FI], work[K.W]
    rho, nq, ndq2 = K.robust_gain(xi, q, dq)
    hk = h * rho
    tangent = iw[KI.TANGENT : KI.TANGENT + 3]
    short = False
    for i in range(n):
        si = de1[i] + lk * frac_i[i]
        s_out[i] = si
        e2_out[i] = math.nan
        s_next, _zeta = KI.reaching(si, hk, h * k2, h * k1, rho_e, 1.0, tangent, i)
        if abs(si) > hk:
            short = True
        acc[i] = ddqr[i] - ((si - s_next) + lkn * ihat[i] - lk * frac_i[i]) / h
    boxed = KI.apply_box(M0, b0, acc, tau, ip, limits, tau_prev, iw, saturated, h)
    KI.adapt(ip, boxed, adaptive, eta, h, xi, xi_out, s_out, nq, ndq2, short)
    counter[0] += 1.0


class AFTFOSMC(FractionalSMC):
    kind = "aftfosmc"
    label = "AFTFOSMC (R-B)"
    source = "a reconstruction (R-B) of the paper's comparison baseline, whose source was not available"
    search_space = {"lam": (1.0, 100.0, True), "gamma": (0.5, 0.99, False), "alpha": (0.5, 0.999, False),
                    "k1": (10.0, 1000.0, True), "k2": (1.0, 100.0, True), "rho": (0.1, 0.95, False),
                    "governor_acceleration": GOVERNOR_RANGE}
    tuned_by_default = ("lam", "k1", "k2")
    compare_entries = {"AFTFOSMC explicit": {"controller.discretization": "explicit"},
                       "AFTFOSMC implicit": {"controller.discretization": "implicit"}}
    kernel = staticmethod(aftfosmc_step)
    implicit_kernel = staticmethod(implicit_aftfosmc_step)
    reads_actuator = True

    def __init__(self, nominal, gains: AFTFOSMCGains = AFTFOSMCGains(), adaptation: Adaptation = Adaptation(),
                 options: ControllerOptions | None = None, *, control_dt: float, horizon: float,
                 discretization: Discretization | None = None, torque_limit=None, rate_limit: float | None = None):
        super().__init__(nominal, options, order=gains.alpha, control_dt=control_dt, horizon=horizon, discretization=discretization,
                         torque_limit=torque_limit, rate_limit=rate_limit)
        self.gains = gains
        self.adaptation = adaptation

    @classmethod
    def from_config(cls, keys):
        """controller.lam, gamma, alpha, k1, k2, rho (each falling back to the proposed method's
        key, OLD_NAMES), eta1..eta3, xi0, the options, the discretisation."""
        return {"gains": keys.build(AFTFOSMCGains, old_names=OLD_NAMES), "adaptation": keys.build(Adaptation),
                "options": keys.build(ControllerOptions), "discretization": keys.build(Discretization)}

    def _gains_vector(self) -> np.ndarray:
        return self.gains.packed()
