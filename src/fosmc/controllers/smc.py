"""Classic sliding mode with a boundary layer (Slotine & Li, *Applied Nonlinear Control*, 1991,
sec. 7.1-7.2 and 9.2), on the nominal inverse dynamics:

    s = e' + lam e,   tau = M0(q) (q''_d - lam e' - k sat(s / phi)) + b0(q, q'),

sat the unit saturation (phi = 0: sign). Outside the layer |s_i| <= phi, s_i' s_i <= -(k - D) |s_i|
for a lumped uncertainty |D| <= k in acceleration units, so s reaches the layer in finite time;
inside it the law is linear with the bandwidth k / phi, and e stays within about phi / lam.

Config keys ``controller.smc_lam`` (1/s), ``smc_k`` (rad/s^2) and ``smc_phi`` (rad/s,
0 <= phi). e2 is NaN and xi 0.
"""

from __future__ import annotations

from dataclasses import dataclass

from .._lazy import lazy_module
from .classic import ClassicLaw
from .gains import check_range

K = lazy_module("fosmc.controllers.blocks")
C = lazy_module("fosmc.controllers.classic_blocks")


@dataclass(frozen=True)
class SMCGains:
    """The defaults hold the paper's arm within 1e-3 rad (docs/baselines.md)."""

    lam: float = 20.0
    k: float = 30.0
    phi: float = 0.05

    def __post_init__(self) -> None:
        check_range("lam", self.lam, 0.0)
        check_range("k", self.k, 0.0)
        check_range("phi", self.phi, 0.0, low_closed=True)


def smc_step(P, L, S, X):
    """One step of the boundary-layer sliding mode (module docstring)."""
    n = L[0]
    q, dq, qd, dqd, ddqd, M0, b0, tau, s_out, e2_out, xi_out = K.io(X, n)
    g, _h, _limits, _v, _sat, _tangent, work, counter = C.classic_blocks(P, L, S)
    a = work[0]
    lam, k, phi = g[0], g[1], g[2]
    for i in range(n):
        e, de = q[i] - qd[i], dq[i] - dqd[i]
        si = de + lam * e
        a[i] = ddqd[i] - lam * de - k * C.saturation(si, phi)
        s_out[i] = si
    C.inverse_dynamics(M0, b0, a, tau, e2_out, xi_out)
    counter[0] += 1.0


class SlidingMode(ClassicLaw):
    kind = "smc"
    label = "sliding mode (boundary layer)"
    gains_class = SMCGains
    key_prefix = "smc_"
    kernel = staticmethod(smc_step)
