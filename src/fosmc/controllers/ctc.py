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


def ctc_step(P, L, S, X):
    """One step of computed torque with PD (module docstring)."""
    n = L[0]
    q, dq, qd, dqd, ddqd, M0, b0, tau, s_out, e2_out, xi_out = K.io(X, n)
    g, _h, _limits, _v, _sat, _tangent, work, counter = C.classic_blocks(P, L, S)
    a = work[0]
    kp, kd = g[0], g[1]
    for i in range(n):
        e, de = q[i] - qd[i], dq[i] - dqd[i]
        a[i] = ddqd[i] - kd * de - kp * e
        s_out[i] = de + (kp / kd) * e
    C.inverse_dynamics(M0, b0, a, tau, e2_out, xi_out)
    counter[0] += 1.0


class ComputedTorque(ClassicLaw):
    kind = "ctc"
    label = "computed torque (PD)"
    gains_class = CTCGains
    key_prefix = "ctc_"
    kernel = staticmethod(ctc_step)
