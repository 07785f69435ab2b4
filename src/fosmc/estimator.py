"""The state estimator inside the controller: what turns the sensor's q (quantised, delayed,
perhaps noisy, perhaps without a velocity) into the q and dq the law reads.

It runs on the controller's clock, after the sensor and before the nominal model and the law,
in every engine and in [`fosmc.realtime.RealTimeController`][fosmc.realtime.RealTimeController] (the kernels are in
[`fosmc.engines.estimate`][fosmc.engines.estimate]). Kinds (``[estimator] kind``):

* ``none``: the law reads the sensor's output as it is.
* ``difference``: q as measured; dq the backward difference of the measured q over the control
  period h through the first-order low-pass ``v += alpha (raw - v)``,
  ``alpha = 1 - exp(-2 pi cutoff h)`` (``cutoff``, Hz; none: alpha = 1).
* ``kalman``: per joint, a Kalman filter on [q, dq] with the nominal model's acceleration
  ``a = M0^-1 (tau - b0)`` as its input (tau: the torque the actuator applied, M0 and b0 at the
  estimate the law read): prediction over h with ``a`` held, update with the measured q.
  Measurement variance ``q_resolution^2 / 12 + noise_q^2`` (the quantisation as uniform noise);
  process noise: an acceleration error constant over each period with standard deviation
  ``accel_noise`` (rad/s^2).
* ``eso``: the same with a third state per joint, a lumped acceleration disturbance ``w``
  (``dq' = a + w``) that changes over each period by a random step of standard deviation
  ``disturbance_noise * h`` (``disturbance_noise``, rad/s^3): an extended-state observer.
* ``levant``: Levant's second-order robust exact differentiator on the measured q (Euler steps
  over h), ``lipschitz`` a bound on |q'''| (rad/s^3); it uses no model.

With ``sensor.delay = d`` periods the measurement at sample k is that of sample k - d: the filter
runs on the measurement's time (its prediction uses the acceleration applied then), and with
``predict_delay`` its estimate is carried forward over the d periods with the accelerations
applied since (the model's prediction); without, the law reads the estimate of sample k - d.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import OptionError

KINDS = ("none", "difference", "kalman", "eso", "levant")
NONE, DIFFERENCE, KALMAN, ESO, LEVANT = range(len(KINDS))
MODEL_KINDS = (KALMAN, ESO)  # kinds that predict with the nominal model's acceleration

# the filters' initial covariance: q as measured (its variance, at least this floor), dq and w unknown
INITIAL_Q_VARIANCE_FLOOR = 1e-12  # rad^2
INITIAL_DQ_VARIANCE = 1.0  # (rad/s)^2
INITIAL_W_VARIANCE = 100.0  # (rad/s^2)^2
# Levant's coefficients for the second-order differentiator (Levant 2003, Int. J. Control 76)
LEVANT_LAMBDA = (3.0, 1.5, 1.1)


def _positive(name: str, value, unit: str) -> None:
    if not (isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0 and math.isfinite(value)):
        raise OptionError(f"estimator.{name}", value, f"> 0 ({unit}), finite")


@dataclass(frozen=True)
class EstimatorSpec:
    """The estimator's settings (see the module docstring for what each means). A key that
    another kind reads must be left at None."""

    kind: str = "none"
    cutoff: float | None = None  # difference: the low-pass cutoff (Hz; None: no filter)
    accel_noise: float | None = None  # kalman, eso (rad/s^2)
    disturbance_noise: float | None = None  # eso (rad/s^3)
    lipschitz: float | None = None  # levant (rad/s^3)
    predict_delay: bool = False  # carry the estimate over sensor.delay with the model

    KEYS = {"difference": ("cutoff",), "kalman": ("accel_noise",), "eso": ("accel_noise", "disturbance_noise"),
            "levant": ("lipschitz",), "none": ()}
    REQUIRED = {"kalman": ("accel_noise",), "eso": ("accel_noise", "disturbance_noise"), "levant": ("lipschitz",)}
    UNITS = {"cutoff": "Hz", "accel_noise": "rad/s^2", "disturbance_noise": "rad/s^3", "lipschitz": "rad/s^3"}

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise OptionError("estimator.kind", self.kind, f"one of {list(KINDS)}")
        for name, unit in self.UNITS.items():
            value = getattr(self, name)
            if value is None:
                if name in self.REQUIRED.get(self.kind, ()):
                    raise OptionError(f"estimator.{name}", None, f"> 0 ({unit})",
                                      reason=f"is missing: estimator.kind = {self.kind!r} needs it")
                continue
            if name not in self.KEYS[self.kind]:
                readers = [k for k, keys in self.KEYS.items() if name in keys]
                raise OptionError(f"estimator.{name}", value, f"unset with estimator.kind = {self.kind!r}",
                                  reason=f"is read only by estimator.kind = {' or '.join(map(repr, readers))}")
            _positive(name, value, unit)
            object.__setattr__(self, name, float(value))
        if not isinstance(self.predict_delay, bool):
            raise OptionError("estimator.predict_delay", self.predict_delay, "true or false")
        if self.predict_delay and self.kind == "none":
            raise OptionError("estimator.predict_delay", True, "false with estimator.kind = 'none'",
                              reason="needs an estimator: with kind = 'none' the law reads the sensor as it is")

    @property
    def code(self) -> int:
        return KINDS.index(self.kind)

    @property
    def uses_model(self) -> bool:
        """The estimator reads the nominal model's acceleration from the applied torque."""
        return self.code in MODEL_KINDS or self.predict_delay

    def alpha(self, control_dt: float) -> float:
        """The difference's low-pass coefficient (1: no filter)."""
        return 1.0 if self.cutoff is None else -math.expm1(-2 * math.pi * self.cutoff * control_dt)
