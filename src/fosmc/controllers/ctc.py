"""Computed torque with PD (inverse dynamics control; Spong, Hutchinson & Vidyasagar, *Robot
Modeling and Control*, 2006, sec. 8.3; Craig, *Introduction to Robotics*, ch. 10):

    tau = M0(q) (q''_d - kd e' - kp e) + C0(q, q') q' + G0(q),   e = q - q_d,

with the nominal model's M0 and bias b0 = C0 q' + G0. With a perfect model the error obeys
e'' + kd e' + kp e = 0; a model error or a disturbance d leaves e of about M0^-1 d / kp, so the
gains trade accuracy against the torque noise kd passes from the velocity measurement.

Config keys ``controller.ctc_kp`` (1/s^2) and ``ctc_kd`` (1/s), both > 0. Logged s is the
composite error e' + (kp / kd) e; e2 is NaN and xi 0 (the law has neither).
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
class CTCGains:
    """kp = omega^2, kd = 2 zeta omega of the error dynamics; the defaults (omega = 60 rad/s,
    zeta = 1) hold the paper's arm within 1e-3 rad of its reference under the paper's model
    error and disturbance (docs/baselines.md)."""

    kp: float = 3600.0
    kd: float = 120.0

    def __post_init__(self) -> None:
        check_range("kp", self.kp, 0.0)
        check_range("kd", self.kd, 0.0)


CTCSlot = field_slots(CTCGains)  # the kernel reads g[CTCSlot.NAME]


def ctc_step(P, L, S, X):
    """One step of computed torque with PD (module docstring)."""
    n = L[0]
    io = K.io(X, n)
    q, dq, qd, dqd, ddqd, M0, b0, tau, s_out = io.q, io.dq, io.qd, io.dqd, io.ddqd, io.M0, io.b0, io.tau, io.s
    e2_out, xi_out = io.e2, io.xi
    cb = C.classic_blocks(P, L, S)
    g, work, counter = cb.gains, cb.work, cb.counter
    a = work[0]
    G = CTCSlot
    kp, kd = g[G.KP], g[G.KD]
    for i in range(n):
        e, de = q[i] - qd[i], dq[i] - dqd[i]
        a[i] = ddqd[i] - kd * de - kp * e
        s_out[i] = de + (kp / kd) * e
    C.inverse_dynamics(M0, b0, a, tau, e2_out, xi_out)
    counter[0] += 1.0


class ComputedTorque(ClassicLaw):
    kind = "ctc"
    label = "computed torque (PD)"
    source = "Spong, Hutchinson & Vidyasagar, *Robot Modeling and Control*, 2006, §8.3"
    search_space = {"ctc_kp": (100.0, 1e5, True), "ctc_kd": (5.0, 500.0, True)}
    tuned_by_default = ("ctc_kp", "ctc_kd")
    compare_entries = {"computed torque": {}}
    gains_class = CTCGains
    key_prefix = "ctc_"
    kernel = staticmethod(ctc_step)
