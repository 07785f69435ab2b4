"""Actuator and joint faults as timed events (``[[fault]]``), and the actuator's lag.

A fault acts from the first control sample at or after its ``time`` (the torque is held over
each control period, so a fault that starts between two samples starts at the next one):

* ``effectiveness`` (``factor`` in [0, 1]): the joint's actuator delivers factor x its torque;
* ``bias`` (``value``, N m or N): the actuator adds ``value`` to what it delivers;
* ``lock``: the joint stops and stays where it is. The stop is a plastic impact: the locked
  joint's velocity becomes 0 and the other joints keep their generalized momentum
  (dq_F+ = M_FF^-1 (M dq-)_F); from then on the plant integrates the other joints with the
  locked one held (its acceleration 0, its constraint torque whatever holds it). The logged
  torque of a locked joint is still what its motor is commanded.

Of two faults of the same kind on the same joint, the later one replaces the earlier (a factor
is relative to the healthy actuator, not to the previous fault). Between the law and the plant
the order is: torque box and slew limit, then the lag (``actuator.lag``), then the faults: the
joint receives ``factor * y(t) + bias``, where ``T y' = tau_k - y`` from ``y(0) = 0``,
with tau_k the boxed torque held over the period; the lag is integrated exactly, evaluated at
every RK4 stage of the plant (a MuJoCo plant holds it over each of its steps). ``tau`` in the
result stays the actuator's command (after the box); ``tau_delivered`` is delivered(t_k).

This module reads configs into [`FaultSpec`][fosmc.faults.FaultSpec] s and packs them; it imports nothing
heavy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import OptionError

KINDS = ("effectiveness", "bias", "lock")
EFFECTIVENESS, BIAS, LOCK = range(3)


@dataclass(frozen=True)
class FaultSpec:
    """One fault: ``kind`` (KINDS), ``joint`` (its index, 0-based), ``time`` (s, >= 0), and
    ``factor`` (effectiveness) or ``value`` (bias). ``where`` names it in errors (``fault[0]``)."""

    kind: str
    joint: int
    time: float
    factor: float | None = None
    value: float | None = None
    where: str = "fault"

    def __post_init__(self) -> None:
        w = self.where
        if self.kind not in KINDS:
            raise OptionError(f"{w}.kind", self.kind, f"one of {list(KINDS)}")
        if not (isinstance(self.joint, int) and not isinstance(self.joint, bool) and self.joint >= 0):
            raise OptionError(f"{w}.joint", self.joint, "a joint index >= 0")
        if not (_number(self.time) and self.time >= 0):
            raise OptionError(f"{w}.time", self.time, ">= 0 (s)")
        wanted = {"effectiveness": "factor", "bias": "value"}.get(self.kind)
        for key in ("factor", "value"):
            given = getattr(self, key) is not None
            if given and key != wanted:
                raise OptionError(f"{w}.{key}", getattr(self, key), f"absent for kind = {self.kind!r}",
                                  reason=f"does not apply to kind = {self.kind!r}" +
                                         (f" (it takes {wanted})" if wanted else " (it takes no value)"))
            if not given and key == wanted:
                raise OptionError(f"{w}.{key}", None, "a number", reason=f"is required for kind = {self.kind!r}")
        if self.factor is not None and not (_number(self.factor) and 0.0 <= self.factor <= 1.0):
            raise OptionError(f"{w}.factor", self.factor, "in [0, 1] (the fraction of the torque delivered)")
        if self.value is not None and not _number(self.value):
            raise OptionError(f"{w}.value", self.value, "a finite number (N m or N)")

    def first_sample(self, control_dt: float) -> int:
        """The first control sample at or after ``time``."""
        return max(int(math.ceil(self.time / control_dt - 1e-9)), 0)

    def describe(self, joint_names: tuple[str, ...] = ()) -> dict:
        """The fault as summary.json lists it."""
        out = {"kind": self.kind, "joint": self.joint + 1, "time": float(self.time)}
        if self.joint < len(joint_names):
            out["joint_name"] = joint_names[self.joint]
        if self.factor is not None:
            out["factor"] = float(self.factor)
        if self.value is not None:
            out["value"] = float(self.value)
        return out


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def joint_index(joint, names: tuple[str, ...], n: int, where: str) -> int:
    """A fault's ``joint`` (a joint name, or its 1-based position in the model's joint order) as
    an index."""
    if isinstance(joint, str):
        if joint in names:
            return names.index(joint)
        raise OptionError(f"{where}.joint", joint, f"one of {list(names)} or 1 .. {n}",
                          reason=f"is not a joint of the model (joints: {', '.join(names) or 'none'}; or give its "
                                 f"position 1 .. {n})")
    if isinstance(joint, int) and not isinstance(joint, bool) and 1 <= joint <= n:
        return joint - 1
    raise OptionError(f"{where}.joint", joint, f"a joint name or a position 1 .. {n}")


def fault_table(faults, control_dt: float, n: int) -> np.ndarray:
    """The faults as the loop reads them: (F, 4) rows (kind code, joint, first sample, factor or
    value), in the order they take effect (a stable sort by first sample: of two on the same
    sample, the later in the config wins)."""
    rows = []
    for f in faults:
        if f.joint >= n:
            raise OptionError(f"{f.where}.joint", f.joint + 1, f"a position 1 .. {n}")
        value = f.factor if f.kind == "effectiveness" else (f.value if f.kind == "bias" else 0.0)
        rows.append((KINDS.index(f.kind), f.joint, f.first_sample(control_dt), value))
    table = np.array(rows, dtype=float).reshape(-1, 4)
    return np.ascontiguousarray(table[np.argsort(table[:, 2], kind="stable")])


def lock_samples(faults, control_dt: float, n: int) -> np.ndarray:
    """The first sample at which each of n joints locks (inf: never)."""
    out = np.full(n, np.inf)
    for f in faults:
        if f.kind == "lock":
            out[f.joint] = min(out[f.joint], f.first_sample(control_dt))
    return out


def lag_decays(lag: np.ndarray, plant_dt: float) -> tuple[np.ndarray, np.ndarray]:
    """exp(-h/(2T)) and exp(-h/T) per joint for a plant step h; (0, 0) where T = 0 (no lag)."""
    lag = np.asarray(lag, dtype=float)
    with np.errstate(divide="ignore"):
        inv = np.where(lag > 0, 1.0 / np.where(lag > 0, lag, 1.0), np.inf)
    return np.exp(-0.5 * plant_dt * inv), np.exp(-plant_dt * inv)


def impact(M: np.ndarray, dq: np.ndarray, locked: np.ndarray) -> np.ndarray:
    """The velocity after the joints ``locked`` (a 0/1 mask) stop in a plastic impact: 0 for them,
    and for the others the solution of M_FF dq_F+ = (M dq)_F (their momentum kept)."""
    return locked_acceleration(M, M @ dq, locked)  # the same reduced system, for the momentum


def locked_acceleration(M: np.ndarray, force: np.ndarray, locked: np.ndarray) -> np.ndarray:
    """The acceleration with the joints ``locked`` (0/1 mask) held: 0 for them, M_FF^-1 force_F
    for the others (``force`` = tau + tau_d - C dq - G)."""
    free = locked == 0
    out = np.zeros_like(force)
    out[free] = np.linalg.solve(M[np.ix_(free, free)], force[free])
    return out
