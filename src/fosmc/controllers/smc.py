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
from ..slots import field_slots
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


SMCSlot = field_slots(SMCGains)  # the kernel reads g[SMCSlot.NAME]


def smc_step(P, L, S, X):
    """One step of the boundary-layer sliding mode (module docstring)."""
    n = L[0]
    io = K.io(X, n)
    q, dq, qd, dqd, ddqd, M0, b0, tau, s_out = io.q, io.dq, io.qd, io.dqd, io.ddqd, io.M0, io.b0, io.tau, io.s
    e2_out, xi_out = io.e2, io.xi
    cb = C.classic_blocks(P, L, S)
    g, work, counter = cb.gains, cb.work, cb.counter
    a = work[0]
    G = SMCSlot
    lam, k, phi = g[G.LAM], g[G.K], g[G.PHI]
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
    source = "Slotine & Li, *Applied Nonlinear Control*, 1991, §7.1–7.2"
    search_space = {"smc_lam": (1.0, 100.0, True), "smc_k": (1.0, 300.0, True), "smc_phi": (1e-3, 1.0, True)}
    tuned_by_default = ("smc_lam", "smc_k", "smc_phi")
    compare_entries = {"sliding mode": {}}
    gains_class = SMCGains
    key_prefix = "smc_"
    kernel = staticmethod(smc_step)
