"""Nonsingular terminal sliding mode (Feng, Yu & Man, Automatica 38(12), 2002), on the nominal
inverse dynamics:

    s = e + (1 / beta) e'^[p/q],   tau = M0 (q''_d - beta (q / p) e'^[2 - p/q] - k sat(s / phi)) + b0,

x^[r] = |x|^r sign(x), 1 < p/q < 2 (the paper takes p, q odd integers so that real powers of
negative numbers exist; with x^[r] any ratio in the range works). On s = 0 the error reaches 0
in finite time, t = p / (p - q) |e|^(1 - q/p) / beta^(q/p); the exponent 2 - p/q lies in (0, 1),
so the control stays bounded where e' = 0 (the singularity of the original terminal sliding
mode is avoided). sat as in the boundary-layer law (phi = 0: sign, the paper's law).

Config keys ``controller.ntsm_beta``, ``ntsm_p``, ``ntsm_q``, ``ntsm_k`` (all > 0, 1 < p/q < 2)
and ``ntsm_phi`` (>= 0). e2 is NaN and xi 0.
"""

from __future__ import annotations

from dataclasses import dataclass

from .._lazy import lazy_module
from ..errors import GainError
from ..slots import field_slots
from .classic import ClassicLaw
from .gains import check_range

K = lazy_module("fosmc.controllers.blocks")
C = lazy_module("fosmc.controllers.classic_blocks")


@dataclass(frozen=True)
class NTSMGains:
    """The defaults hold the paper's arm within 1e-3 rad (docs/baselines.md)."""

    beta: float = 10.0
    p: float = 5.0
    q: float = 3.0
    k: float = 40.0
    phi: float = 0.01

    def __post_init__(self) -> None:
        for name in ("beta", "p", "q", "k"):
            check_range(name, getattr(self, name), 0.0)
        check_range("phi", self.phi, 0.0, low_closed=True)
        if not 1.0 < self.p / self.q < 2.0:
            raise GainError("p", self.p, f"1 < p/q < 2 (q = {self.q})")


NTSMSlot = field_slots(NTSMGains)  # the kernel reads g[NTSMSlot.NAME]


def ntsm_step(P, L, S, X):
    """One step of the nonsingular terminal sliding mode (module docstring); gains in NTSMSlot."""
    n = L[0]
    io = K.io(X, n)
    q, dq, qd, dqd, ddqd, M0, b0, tau, s_out = io.q, io.dq, io.qd, io.dqd, io.ddqd, io.M0, io.b0, io.tau, io.s
    e2_out, xi_out = io.e2, io.xi
    cb = C.classic_blocks(P, L, S)
    g, work, counter = cb.gains, cb.work, cb.counter
    a = work[0]
    G = NTSMSlot
    beta, r, k, phi = g[G.BETA], g[G.P] / g[G.Q], g[G.K], g[G.PHI]
    for i in range(n):
        e, de = q[i] - qd[i], dq[i] - dqd[i]
        si = e + K.sig(de, r) / beta
        a[i] = ddqd[i] - (beta / r) * K.sig(de, 2.0 - r) - k * C.saturation(si, phi)
        s_out[i] = si
    C.inverse_dynamics(M0, b0, a, tau, e2_out, xi_out)
    counter[0] += 1.0


class TerminalSlidingMode(ClassicLaw):
    kind = "ntsm"
    label = "nonsingular terminal sliding mode"
    source = "Feng, Yu & Man, *Automatica* 38(12), 2002"
    search_space = {"ntsm_beta": (1.0, 100.0, True), "ntsm_k": (1.0, 300.0, True), "ntsm_phi": (1e-3, 1.0, True)}
    tuned_by_default = ("ntsm_beta", "ntsm_k", "ntsm_phi")
    compare_entries = {"terminal sliding mode": {}}
    gains_class = NTSMGains
    key_prefix = "ntsm_"
    kernel = staticmethod(ntsm_step)
