"""Fault detection: a generalized-momentum observer on the controller's model, and an alarm rule.

The observer (De Luca and Mattone's residual) compares the momentum p = M0(q) dq of what the
controller read with the momentum its model predicts from the torque it applied:

    r(t) = K_O [ p(t) - p(0) - int_0^t (tau + C0(q, dq)^T dq - g0(q) - F0(dq) + r) ds ]

so that dr/dt = K_O (tau_ext - r): r follows, through a first-order lag of rate K_O per joint,
whatever torque the model does not explain (a fault, a disturbance, the model's own error).
With b0 = C0 dq + g0 + F0 (the nominal model's bias, friction included) the integrand is
tau - b0 + (C0 + C0^T) dq. In discrete time, at the control samples t_k = k h, with the
integral a forward rectangle rule over the held torque:

    I_k = I_(k-1) + h (tau_(k-1) - b0_(k-1) + (C0 + C0^T)_(k-1) dq_(k-1) + r_(k-1)),   I_0 = 0
    r_k = K_O (p_k - p_0 - I_k)

with q, dq what the law read at t_k (the sensor's, or the estimator's output) and tau the
torque the controller applied (after the box: what it knows). r_k uses only samples up to k,
so computing it from the run's logs gives the numbers an online observer would; the
controller does not use it (reconfiguring after a detection is not modelled).

The alarm of joint i is raised at the first t_k at which |r_i| has exceeded its threshold for
``persistence`` seconds without interruption (persistence 0: the first sample above it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import OptionError


@dataclass(frozen=True)
class DetectionSpec:
    """``[detection]``: the observer's gain K_O (1/s), the alarm threshold on |r| (N m or N) and
    the persistence (s); gain and threshold one value or one per joint."""

    gain: float | tuple[float, ...] = 50.0
    threshold: float | tuple[float, ...] = 1.0
    persistence: float = 0.0

    def __post_init__(self) -> None:
        for key in ("gain", "threshold"):
            value = getattr(self, key)
            values = value if isinstance(value, (tuple, list)) else (value,)
            if not values or not all(_positive(v) for v in values):
                raise OptionError(f"detection.{key}", value, "> 0, one value or one per joint")
            object.__setattr__(self, key, tuple(float(v) for v in values) if len(values) > 1 else float(values[0]))
        if not (_positive(self.persistence) or self.persistence == 0):
            raise OptionError("detection.persistence", self.persistence, ">= 0 (s)")

    def per_joint(self, key: str, n: int) -> np.ndarray:
        """``gain`` or ``threshold`` as n per-joint values."""
        from .scenario import per_joint

        return per_joint(f"detection.{key}", getattr(self, key), n)


def _positive(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0


def momentum_residual(model, t: np.ndarray, q: np.ndarray, dq: np.ndarray, tau: np.ndarray,
                      gain: np.ndarray) -> np.ndarray:
    """The observer's residual r_k at every sample (module docstring) of ``model`` (the nominal:
    mass_and_bias and coriolis_matrix) from what the law read (q, dq) and the applied tau."""
    K, n = q.shape
    h = float(t[1] - t[0]) if K > 1 else 0.0
    r = np.zeros((K, n))
    M, b = np.empty((n, n)), np.empty(n)
    model.mass_and_bias(q[0], dq[0], M, b)
    p0 = M @ dq[0]
    integral = np.zeros(n)
    for k in range(1, K):
        C = model.coriolis_matrix(q[k - 1], dq[k - 1])
        integral += h * (tau[k - 1] - b + (C + C.T) @ dq[k - 1] + r[k - 1])
        model.mass_and_bias(q[k], dq[k], M, b)
        r[k] = gain * (M @ dq[k] - p0 - integral)
    return r


def first_alarms(t: np.ndarray, r: np.ndarray, threshold: np.ndarray, persistence: float) -> list[float | None]:
    """Per joint, the first time at which |r| has stayed above the threshold for ``persistence``
    seconds (None: never)."""
    out: list[float | None] = []
    for i in range(r.shape[1]):
        above = np.abs(r[:, i]) > threshold[i]
        alarm = None
        start = None
        for k in np.flatnonzero(above):
            if start is None or k == 0 or not above[k - 1]:
                start = k
            if t[k] - t[start] >= persistence - 1e-12:
                alarm = float(t[k])
                break
        out.append(alarm)
    return out
