"""Computed torque with PD or PID (inverse dynamics control; Spong, Hutchinson & Vidyasagar,
*Robot Modeling and Control*, 2006, sec. 8.3; Craig, *Introduction to Robotics*, ch. 10):

    tau = M0(q) (q''_d - kd e' - kp e - ki I) + C0(q, q') q' + G0(q),   e = q - q_d,

with the nominal model's M0 and bias b0 = C0 q' + G0. With a perfect model and ki = 0 the error
obeys e'' + kd e' + kp e = 0; a model error or a disturbance d leaves e of about M0^-1 d / kp,
which the integral term (ki > 0) removes for a constant d: the industrial "computed torque with
PID". The integral is the running rectangle sum I_k = I_(k-1) + h e_k (the current sample
included, I = 0 before t = 0). Under the actuator's box (ki > 0 only) the law clips its own torque
and does not advance the integral of a joint it clipped (conditional integration: the box, not
the integral, limits that joint, and an integral that kept growing would overshoot once the
box lets go).

Config keys ``controller.ctc_kp`` (1/s^2) and ``ctc_kd`` (1/s), both > 0, ``ctc_ki`` (1/s^3,
>= 0; 0, the default, is PD: every result as before). Logged s is the composite error
e' + (kp / kd) e; e2 is NaN and xi 0 (the law has neither).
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
    ki: float = 0.0

    def __post_init__(self) -> None:
        check_range("kp", self.kp, 0.0)
        check_range("kd", self.kd, 0.0)
        check_range("ki", self.ki, 0.0, low_closed=True)


CTCSlot = field_slots(CTCGains)  # the kernel reads g[CTCSlot.NAME]


def ctc_step(P, L, S, X):
    """One step of computed torque with PD, or PID when ki > 0 (module docstring)."""
    n = L[0]
    io = K.io(X, n)
    q, dq, qd, dqd, ddqd, M0, b0, tau, s_out = io.q, io.dq, io.qd, io.dqd, io.ddqd, io.M0, io.b0, io.tau, io.s
    e2_out, xi_out = io.e2, io.xi
    cb = C.classic_blocks(P, L, S)
    g, h, limits, integral, saturated, work, counter = cb.gains, cb.h, cb.limits, cb.v, cb.saturated, cb.work, cb.counter
    a, before = work[0], work[1]
    G = CTCSlot
    kp, kd, ki = g[G.KP], g[G.KD], g[G.KI]
    for i in range(n):
        e, de = q[i] - qd[i], dq[i] - dqd[i]
        if ki > 0.0:
            before[i] = integral[i]
            integral[i] += h * e
            a[i] = ddqd[i] - kd * de - kp * e - ki * integral[i]
        else:
            a[i] = ddqd[i] - kd * de - kp * e
        s_out[i] = de + (kp / kd) * e
    C.inverse_dynamics(M0, b0, a, tau, e2_out, xi_out)
    if ki > 0.0:
        C.clip_to_box(tau, limits, saturated)
        for i in range(n):
            if saturated[i] != 0.0:
                integral[i] = before[i]  # conditional integration: not advanced on a clipped joint
    counter[0] += 1.0


class ComputedTorque(ClassicLaw):
    kind = "ctc"
    label = "computed torque (PD)"
    source = "Spong, Hutchinson & Vidyasagar, *Robot Modeling and Control*, 2006, §8.3"
    search_space = {"ctc_kp": (100.0, 1e5, True), "ctc_kd": (5.0, 500.0, True), "ctc_ki": (1.0, 1e6, True)}
    tuned_by_default = ("ctc_kp", "ctc_kd")
    # PID starts from k_i = 2e4 and tunes it with the PD gains (compare.TUNED)
    compare_entries = {"computed torque": {},
                       "computed torque + PID": {"controller.ctc_ki": 2e4, "tuned": ("ctc_kp", "ctc_kd", "ctc_ki")}}
    gains_class = CTCGains
    key_prefix = "ctc_"
    kernel = staticmethod(ctc_step)
    reads_actuator = True  # with ki > 0 it clips to the box itself, for its anti-windup
