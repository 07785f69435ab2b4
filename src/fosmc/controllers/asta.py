"""Adaptive-gain super-twisting (Shtessel, Taleb & Plestan, "A novel adaptive-gain supertwisting
sliding mode controller: methodology and application", Automatica 48(5), 2012): the law of
[`fosmc.controllers.sta`][fosmc.controllers.sta] with gains that adapt instead of being sized from a known bound on
the uncertainty's derivative:

    u = -alpha_i |s_i|^(1/2) sign(s_i) + v_i,   v_i' = -beta_i sign(s_i),   beta_i = 2 eps alpha_i,
    alpha_i' = omega sign(|s_i| - mu),   alpha_i >= alpha_min,   alpha_i(0) = alpha0,

on s = e' + lam e and tau = M0 (q''_d - lam e' + u) + b0. The paper writes the rate as
omega1 sqrt(gamma1 / 2); ``omega`` is that product. alpha grows while |s| is above mu and
shrinks below it, so it settles near the smallest gain that keeps the real sliding mode
|s| <= mu.

Both discretisations of the known-bound law (``controller.discretization``), with the gains of
step k frozen over the step and then advanced, alpha_{k+1} = max(alpha_min, alpha_k +
h omega sign(|s_k| - mu)):

* ``explicit``: u_k = -alpha_k |s_k|^(1/2) sign(s_k) + v_k, v_{k+1} = v_k - h beta_k sign(s_k);
* ``implicit``: the implicit super-twisting step of [`fosmc.controllers.sta`][fosmc.controllers.sta] with
  k1 = alpha_k, k2 = beta_k.

Both read the torque box: the torque is clipped to it, and a clipped joint neither integrates v
nor raises alpha (anti-windup; an adaptive gain under a box it cannot beat would grow without
end).

Config keys ``controller.asta_lam`` (1/s), ``asta_omega`` (rad^(1/2)/s^(5/2)), ``asta_mu``
(rad/s), ``asta_eps`` (1/s), ``asta_alpha0`` and ``asta_alpha_min`` (rad^(1/2)/s^(3/2),
0 < alpha_min <= alpha0), and ``controller.discretization``. e2 is NaN; xi logs alpha of joints
1-3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._lazy import lazy_module
from ..errors import GainError
from .gains import check_range
from ..slots import field_slots
from .sta import SuperTwisting

K = lazy_module("fosmc.controllers.blocks")
C = lazy_module("fosmc.controllers.classic_blocks")
KI = lazy_module("fosmc.controllers.implicit_blocks")


@dataclass(frozen=True)
class AdaptiveSTAGains:
    """The defaults hold the paper's arm within 1e-3 rad (docs/baselines.md)."""

    lam: float = 20.0
    omega: float = 50.0
    mu: float = 0.01
    eps: float = 3.0
    alpha0: float = 5.0
    alpha_min: float = 0.5

    def __post_init__(self) -> None:
        for name in ("lam", "omega", "mu", "eps", "alpha_min"):
            check_range(name, getattr(self, name), 0.0)
        if not self.alpha0 >= self.alpha_min:
            raise GainError("alpha0", self.alpha0, f"alpha0 >= alpha_min (alpha_min = {self.alpha_min})")


AdaptiveSTASlot = field_slots(AdaptiveSTAGains)  # the kernel reads g[AdaptiveSTASlot.NAME]


def asta_step(P, L, S, X):
    """One explicit adaptive super-twisting step (module docstring); gains in AdaptiveSTASlot."""
    n = L[0]
    io = K.io(X, n)
    q, dq, qd, dqd, ddqd, M0, b0, tau, s_out = io.q, io.dq, io.qd, io.dqd, io.ddqd, io.M0, io.b0, io.tau, io.s
    e2_out, xi_out = io.e2, io.xi
    cb = C.classic_blocks(P, L, S)
    g, h, limits, v, saturated, work, counter = cb.gains, cb.h, cb.limits, cb.v, cb.saturated, cb.work, cb.counter
    alpha = C.adapted_gain(S, L)
    a, rate, zeta_of = work[0], work[1], work[2]
    G = AdaptiveSTASlot
    lam, omega, mu, eps, alpha_min = g[G.LAM], g[G.OMEGA], g[G.MU], g[G.EPS], g[G.ALPHA_MIN]
    for i in range(n):
        e, de = q[i] - qd[i], dq[i] - dqd[i]
        si = de + lam * e
        sgn = 1.0 if si > 0.0 else (-1.0 if si < 0.0 else 0.0)
        a[i] = ddqd[i] - lam * de - alpha[i] * math.sqrt(abs(si)) * sgn + v[i]
        zeta_of[i] = sgn
        rate[i] = h * omega * (1.0 if abs(si) > mu else -1.0)
        s_out[i] = si
    C.adaptive_twisting_torque(M0, b0, a, tau, e2_out, xi_out, limits, saturated, v, alpha, zeta_of, rate, h * 2.0 * eps,
                               alpha_min)
    counter[0] += 1.0


def implicit_asta_step(P, L, S, X):
    """One implicit adaptive super-twisting step (module docstring)."""
    n = L[0]
    io = K.io(X, n)
    q, dq, qd, dqd, ddqd, M0, b0, tau, s_out = io.q, io.dq, io.qd, io.dqd, io.ddqd, io.M0, io.b0, io.tau, io.s
    e2_out, xi_out = io.e2, io.xi
    cb = C.classic_blocks(P, L, S)
    g, h, limits, v, saturated, tangent, work = cb.gains, cb.h, cb.limits, cb.v, cb.saturated, cb.tangent, cb.work
    counter = cb.counter
    alpha = C.adapted_gain(S, L)
    a, rate, zeta_of = work[0], work[1], work[2]
    G = AdaptiveSTASlot
    lam, omega, mu, eps, alpha_min = g[G.LAM], g[G.OMEGA], g[G.MU], g[G.EPS], g[G.ALPHA_MIN]
    for i in range(n):
        e, de = q[i] - qd[i], dq[i] - dqd[i]
        si = de + lam * e
        k1, k2 = alpha[i], 2.0 * eps * alpha[i]
        s_next, zeta = KI.reaching(si + h * v[i], h * h * k2, h * k1, 0.0, 0.5, 1.0, tangent, i)
        a[i] = ddqd[i] - lam * de + (s_next - si) / h
        zeta_of[i] = zeta
        rate[i] = h * omega * (1.0 if abs(si) > mu else -1.0)
        s_out[i] = si
    C.adaptive_twisting_torque(M0, b0, a, tau, e2_out, xi_out, limits, saturated, v, alpha, zeta_of, rate, h * 2.0 * eps,
                               alpha_min)
    counter[0] += 1.0


class AdaptiveSuperTwisting(SuperTwisting):
    """The known-bound law's discretisation option and key reading, with adapted gains."""

    kind = "asta"
    label = "adaptive super-twisting"
    source = "Shtessel, Taleb & Plestan, *Automatica* 48(5), 2012"
    search_space = {"asta_lam": (1.0, 100.0, True), "asta_omega": (1.0, 1e3, True), "asta_mu": (1e-3, 1.0, True),
                    "asta_eps": (0.5, 50.0, True), "asta_alpha0": (1.0, 100.0, True)}
    tuned_by_default = ("asta_lam", "asta_omega", "asta_mu")
    compare_entries = {"adaptive super-twisting implicit": {"controller.discretization": "implicit"}}
    gains_class = AdaptiveSTAGains
    key_prefix = "asta_"
    kernel = staticmethod(asta_step)
    implicit_kernel = staticmethod(implicit_asta_step)
    adaptive = True

    def initial_gain(self) -> np.ndarray:
        return np.full(self.n, self.gains.alpha0)
