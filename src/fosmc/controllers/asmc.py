"""Adaptive sliding mode: the boundary-layer law of [`fosmc.controllers.smc`][fosmc.controllers.smc] with a gain that
finds the uncertainty bound itself (Plestan, Shtessel, Brégeault & Poznyak, "New methodologies
for adaptive sliding mode control", Int. J. Control 83(9), 2010):

    s = e' + lam e,   tau = M0 (q''_d - lam e' - k_i sat(s_i / phi)) + b0,
    k_i' = gamma |s_i| sign(|s_i| - eps),   k_i >= k_min,   k_i(0) = k0,

so k_i grows while |s_i| is above the threshold eps and shrinks inside it: no bound on the
uncertainty is needed, and the gain settles near the smallest value that keeps |s_i| about eps
(the error then stays within about eps / lam). Sampled with the control period h:
k_{i,k+1} = max(k_min, k_{i,k} + h gamma |s_{i,k}| sign(|s_{i,k}| - eps)); the step uses k_{i,k}.

Unlike the known-bound law, this one reads the torque box: it clips its own torque to it and does
not raise the gain of a clipped joint (there the box limits the torque, and a growing gain
would only wind up; without a box nothing is clipped).

Config keys ``controller.asmc_lam`` (1/s), ``asmc_gamma`` (1/s^2), ``asmc_eps`` (rad/s),
``asmc_k0`` and ``asmc_k_min`` (rad/s^2, 0 < k_min <= k0) and ``asmc_phi`` (rad/s, >= 0).
e2 is NaN; xi logs the gains k of joints 1-3.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._lazy import lazy_module
from ..errors import GainError
from ..slots import field_slots
from .classic import ClassicLaw
from .gains import check_range

K = lazy_module("fosmc.controllers.blocks")
C = lazy_module("fosmc.controllers.classic_blocks")


@dataclass(frozen=True)
class AdaptiveSMCGains:
    """The defaults hold the paper's arm within 1e-3 rad (docs/baselines.md)."""

    lam: float = 20.0
    gamma: float = 100.0
    eps: float = 0.01
    k0: float = 5.0
    k_min: float = 0.5
    phi: float = 0.05

    def __post_init__(self) -> None:
        for name in ("lam", "gamma", "eps", "k_min"):
            check_range(name, getattr(self, name), 0.0)
        check_range("phi", self.phi, 0.0, low_closed=True)
        if not self.k0 >= self.k_min:
            raise GainError("k0", self.k0, f"k0 >= k_min (k_min = {self.k_min})")


AdaptiveSMCSlot = field_slots(AdaptiveSMCGains)  # the kernel reads g[AdaptiveSMCSlot.NAME]


def asmc_step(P, L, S, X):
    """One step of the adaptive boundary-layer sliding mode (module docstring); gains in AdaptiveSMCSlot."""
    n = L[0]
    io = K.io(X, n)
    q, dq, qd, dqd, ddqd, M0, b0, tau, s_out = io.q, io.dq, io.qd, io.dqd, io.ddqd, io.M0, io.b0, io.tau, io.s
    e2_out, xi_out = io.e2, io.xi
    cb = C.classic_blocks(P, L, S)
    g, h, limits, saturated, work, counter = cb.gains, cb.h, cb.limits, cb.saturated, cb.work, cb.counter
    k = C.adapted_gain(S, L)
    a, rate = work[0], work[1]
    G = AdaptiveSMCSlot
    lam, gamma, eps, k_min, phi = g[G.LAM], g[G.GAMMA], g[G.EPS], g[G.K_MIN], g[G.PHI]
    for i in range(n):
        e, de = q[i] - qd[i], dq[i] - dqd[i]
        si = de + lam * e
        a[i] = ddqd[i] - lam * de - k[i] * C.saturation(si, phi)
        rate[i] = h * gamma * abs(si) * (1.0 if abs(si) > eps else -1.0)
        s_out[i] = si
    C.inverse_dynamics(M0, b0, a, tau, e2_out, xi_out)
    C.clip_to_box(tau, limits, saturated)
    C.adapt(k, rate, k_min, saturated, xi_out)
    counter[0] += 1.0


class AdaptiveSlidingMode(ClassicLaw):
    kind = "asmc"
    label = "adaptive sliding mode"
    source = "Plestan, Shtessel, Brégeault & Poznyak, *Int. J. Control* 83(9), 2010"
    search_space = {"asmc_lam": (1.0, 100.0, True), "asmc_gamma": (1.0, 1e4, True), "asmc_eps": (1e-3, 1.0, True),
                    "asmc_k0": (1.0, 300.0, True), "asmc_phi": (1e-3, 1.0, True)}
    tuned_by_default = ("asmc_lam", "asmc_gamma", "asmc_eps")
    compare_entries = {"adaptive sliding mode": {}}
    gains_class = AdaptiveSMCGains
    key_prefix = "asmc_"
    kernel = staticmethod(asmc_step)
    reads_actuator = True
    adaptive = True

    def initial_gain(self) -> np.ndarray:
        return np.full(self.n, self.gains.k0)
