"""Super-twisting sliding mode (Levant, Int. J. Control 58(6), 1993; gains after Moreno &
Osorio, IEEE TAC 57(4), 2012) on the surface s = e' + lam e and the nominal inverse dynamics:

    tau = M0 (q''_d - lam e' + u) + b0,   u = -k1 |s|^(1/2) sign(s) + v,   v' = -k2 sign(s),

so that s' = u + D for a lumped uncertainty D in acceleration units; with |D'| <= Lip, gains
such as k1 = 1.5 sqrt(Lip), k2 = 1.1 Lip make s = s' = 0 in finite time: a continuous torque
with the robustness of a discontinuous one.

Two discretisations (``controller.discretization``):

* ``explicit``: u_k = -k1 |s_k|^(1/2) sign(s_k) + v_k, v_{k+1} = v_k - h k2 sign(s_k) (forward
  Euler, as usually implemented; chatters with an amplitude of order h);
* ``implicit`` (Brogliato, Polyakov & Efimov, IEEE TAC 65(11), 2020): the nominal prediction
  s_{k+1} = s_k + h u_k with u_k = -k1 |s_{k+1}|^(1/2) sign(s_{k+1}) + v_{k+1} and
  v_{k+1} = v_k - h k2 zeta, zeta in Sgn(s_{k+1}); that is
  s_{k+1} + h k1 |s_{k+1}|^(1/2) sign(s_{k+1}) + h^2 k2 zeta = s_k + h v_k, solved exactly by
  [`fosmc.controllers.implicit_blocks.reaching`][fosmc.controllers.implicit_blocks.reaching] (|s_k + h v_k| <= h^2
  k2: s_{k+1} = 0, the projection; otherwise a quadratic in |s_{k+1}|^(1/2)). The torque is clipped to the actuator
  box and a clipped joint's v is not advanced (conditional integration against windup).

Config keys ``controller.sta_lam`` (1/s), ``sta_k1`` (rad^(1/2)/s^(3/2)), ``sta_k2`` (rad/s^3),
all > 0, and ``controller.discretization``. e2 is NaN and xi 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .._lazy import lazy_module
from ..errors import OptionError
from ..slots import field_slots
from .classic import ClassicLaw
from .gains import check_range
from .implicit import DISCRETIZATIONS
from .law import _kernel_of

K = lazy_module("fosmc.controllers.blocks")
C = lazy_module("fosmc.controllers.classic_blocks")
KI = lazy_module("fosmc.controllers.implicit_blocks")


@dataclass(frozen=True)
class STAGains:
    """The defaults hold the paper's arm within 1e-3 rad (docs/baselines.md)."""

    lam: float = 20.0
    k1: float = 15.0
    k2: float = 100.0

    def __post_init__(self) -> None:
        for name in ("lam", "k1", "k2"):
            check_range(name, getattr(self, name), 0.0)


@dataclass(frozen=True)
class STASampling:
    discretization: str = "explicit"

    def __post_init__(self) -> None:
        if self.discretization not in DISCRETIZATIONS:
            raise OptionError("discretization", self.discretization, f"one of {list(DISCRETIZATIONS)}")


STASlot = field_slots(STAGains)  # the kernel reads g[STASlot.NAME]


def sta_step(P, L, S, X):
    """One explicit super-twisting step (module docstring)."""
    n = L[0]
    io = K.io(X, n)
    q, dq, qd, dqd, ddqd, M0, b0, tau, s_out = io.q, io.dq, io.qd, io.dqd, io.ddqd, io.M0, io.b0, io.tau, io.s
    e2_out, xi_out = io.e2, io.xi
    cb = C.classic_blocks(P, L, S)
    g, h, v, work, counter = cb.gains, cb.h, cb.v, cb.work, cb.counter
    a = work[0]
    G = STASlot
    lam, k1, k2 = g[G.LAM], g[G.K1], g[G.K2]
    for i in range(n):
        e, de = q[i] - qd[i], dq[i] - dqd[i]
        si = de + lam * e
        sgn = 1.0 if si > 0.0 else (-1.0 if si < 0.0 else 0.0)
        a[i] = ddqd[i] - lam * de - k1 * math.sqrt(abs(si)) * sgn + v[i]
        v[i] -= h * k2 * sgn
        s_out[i] = si
    C.inverse_dynamics(M0, b0, a, tau, e2_out, xi_out)
    counter[0] += 1.0


def implicit_sta_step(P, L, S, X):
    """One implicit super-twisting step with the torque box and conditional integration
    (module docstring)."""
    n = L[0]
    io = K.io(X, n)
    q, dq, qd, dqd, ddqd, M0, b0, tau, s_out = io.q, io.dq, io.qd, io.dqd, io.ddqd, io.M0, io.b0, io.tau, io.s
    e2_out, xi_out = io.e2, io.xi
    cb = C.classic_blocks(P, L, S)
    g, h, limits, v, saturated, tangent, work = cb.gains, cb.h, cb.limits, cb.v, cb.saturated, cb.tangent, cb.work
    counter = cb.counter
    a, zeta_of = work[0], work[1]
    G = STASlot
    lam, k1, k2 = g[G.LAM], g[G.K1], g[G.K2]
    for i in range(n):
        e, de = q[i] - qd[i], dq[i] - dqd[i]
        si = de + lam * e
        s_next, zeta = KI.reaching(si + h * v[i], h * h * k2, h * k1, 0.0, 0.5, 1.0, tangent, i)
        a[i] = ddqd[i] - lam * de + (s_next - si) / h
        s_out[i] = si
        zeta_of[i] = zeta  # v advances once the box is known
    C.inverse_dynamics(M0, b0, a, tau, e2_out, xi_out)
    C.clip_to_box(tau, limits, saturated)
    for i in range(n):
        if saturated[i] == 0.0:
            v[i] -= h * k2 * zeta_of[i]
    counter[0] += 1.0


class SuperTwisting(ClassicLaw):
    kind = "sta"
    label = "super-twisting"
    source = "Levant 1993; Moreno & Osorio 2012; implicit: Brogliato, Polyakov & Efimov, IEEE TAC 2020"
    search_space = {"sta_lam": (1.0, 100.0, True), "sta_k1": (1.0, 100.0, True), "sta_k2": (10.0, 2000.0, True)}
    tuned_by_default = ("sta_lam", "sta_k1", "sta_k2")
    compare_entries = {"super-twisting explicit": {"controller.discretization": "explicit"},
                       "super-twisting implicit": {"controller.discretization": "implicit"}}
    gains_class = STAGains
    key_prefix = "sta_"
    kernel = staticmethod(sta_step)
    implicit_kernel = staticmethod(implicit_sta_step)
    reads_actuator = True  # the implicit form clips to the box itself, for its anti-windup

    def __init__(self, nominal, gains=None, sampling: STASampling = STASampling(), *, control_dt: float, horizon: float,
                 torque_limit=None, rate_limit: float | None = None):
        super().__init__(nominal, gains, control_dt=control_dt, horizon=horizon, torque_limit=torque_limit, rate_limit=rate_limit)
        self.sampling = sampling

    @classmethod
    def from_config(cls, keys):
        return {**super().from_config(keys), "sampling": keys.build(STASampling)}

    @property
    def implicit(self) -> bool:
        return self.sampling.discretization == "implicit"

    def kernel_function(self):
        return _kernel_of(type(self), "implicit_kernel" if self.implicit else "kernel")
