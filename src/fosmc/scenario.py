"""What one run is made of: the objects ([`Scenario`][fosmc.scenario.Scenario]) and the run's settings
([`RunSpec`][fosmc.scenario.RunSpec]).

``fosmc.build.build_scenario(config)`` makes both from a config; code that assembles its own
plant or controller makes them directly and passes the scenario to
[`fosmc.simulate.simulate`][fosmc.simulate.simulate].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import OptionError
from .estimator import EstimatorSpec

HOLDS = ("auto", "stage", "step")
VELOCITIES = ("measured", "none")
# the older sensor.velocity values, and what they are now
OLD_VELOCITIES = {"true": "sensor.velocity = 'measured'",
                  "difference": "sensor.velocity = 'none' with estimator.kind = 'difference' (its cutoff: "
                                "estimator.cutoff)"}


def steps_per_period(control_dt: float, plant_dt: float) -> int | None:
    """How many plant steps of ``plant_dt`` make one control period ``control_dt`` (None when it
    is not a whole number >= 1: the plant integrates whole steps per period)."""
    ratio = control_dt / plant_dt
    m = round(ratio)
    return m if m >= 1 and abs(ratio - m) <= 1e-9 * ratio else None


def per_joint(name: str, value, n: int) -> np.ndarray:
    """A setting given as one value or one per joint, as n values (``name`` is its key, for the
    error when there are neither 1 nor n)."""
    values = np.atleast_1d(np.asarray(value, dtype=float))
    if values.size == 1:
        return np.full(n, values[0])
    if values.size != n:
        raise OptionError(name, values.tolist(), f"one value or {n} (one per joint)")
    return values


def torque_box(limit, n: int) -> np.ndarray:
    """``actuator.torque_limit`` (None, one value or one per joint) as n per-joint limits,
    infinite where there is none."""
    if limit is None:
        return np.full(n, np.inf)
    values = np.atleast_1d(np.asarray(limit, dtype=float))
    if values.size == 0 or not np.all(values > 0):
        raise OptionError("actuator.torque_limit", values.tolist(), "> 0 per joint (N m)")
    return per_joint("actuator.torque_limit", values, n)


def _some_positive(value: float | tuple[float, ...]) -> bool:
    """One value, or one per joint, of which some is > 0 (plain Python: every run asks)."""
    return any(v > 0 for v in value) if isinstance(value, tuple) else value > 0


def _one_or_many(name: str, value, allowed: str) -> float | tuple[float, ...]:
    """A sensor setting as given: one float (every joint) or a tuple (one per joint), each >= 0
    and finite; a one-element list is the one value."""
    if type(value) is float and value >= 0 and math.isfinite(value):  # the usual case, checked first
        return value
    many = isinstance(value, (list, tuple, np.ndarray))
    values = [value] if not many else list(value)
    if not values or not all(isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool)
                             and v >= 0 and math.isfinite(v) for v in values):
        raise OptionError(name, list(values) if many else value, allowed)
    return float(values[0]) if len(values) == 1 else tuple(float(v) for v in values)


def _whole(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


# what the loop reads as the actuator's vector and fault table when it reads neither (empty:
# nothing can be written into them, so every run shares them)
_NO_ACTUATOR, _NO_FAULTS = np.empty(0), np.empty((0, 4))


@dataclass(frozen=True)
class ActuatorSpec:
    """Between the law and the plant (``[actuator]``): the torque box |tau_i| <= torque_limit[i]
    (None: unlimited), the slew limit |tau_k - tau_(k-1)| <= rate_limit * control_dt (N m/s;
    None: none) and the motor's first-order ``lag`` (s, one value or one per joint; 0: none,
    [`fosmc.faults`][fosmc.faults]). The law's command is logged as ``tau_cmd``, the boxed torque as
    ``tau``, the delivered one (after lag and faults) as ``tau_delivered``."""

    torque_limit: tuple[float, ...] | None = None
    rate_limit: float | None = None
    lag: float | tuple[float, ...] = 0.0

    def __post_init__(self) -> None:
        if self.torque_limit is not None:
            values = tuple(float(v) for v in np.atleast_1d(self.torque_limit))
            torque_box(values, len(values))  # every value > 0
            object.__setattr__(self, "torque_limit", values)
        r = self.rate_limit
        if r is not None and not (isinstance(r, (int, float)) and r > 0 and math.isfinite(r)):
            raise OptionError("actuator.rate_limit", r, "> 0 (N m/s)")
        object.__setattr__(self, "lag", _one_or_many("actuator.lag", self.lag, ">= 0 (s), one value or one per joint"))

    def lags(self, n: int) -> np.ndarray:
        """The lag's time constant of each of n joints (0: none)."""
        return per_joint("actuator.lag", self.lag, n)

    @property
    def lagged(self) -> bool:
        return _some_positive(self.lag)

    def limits(self, n: int) -> np.ndarray:
        """The torque box as n per-joint limits (infinite when there is none)."""
        return torque_box(self.torque_limit, n)

    @property
    def acts(self) -> bool:
        """A torque box or a rate limit stands between the law's command and the plant."""
        return self.torque_limit is not None or self.rate_limit is not None


@dataclass(frozen=True)
class SensorSpec:
    """What the hardware gives the controller (``[sensor]``): q (and dq where ``velocity`` is
    ``measured``; ``none``: q only, an estimator makes dq) ``delay`` whole control periods late,
    q rounded to the encoder step ``q_resolution`` (0: exact), with white noise of standard
    deviations ``noise_q``, ``noise_dq`` drawn from ``noise_seed`` (the logs keep the true state)."""

    delay: int = 0
    q_resolution: float | tuple[float, ...] = 0.0
    velocity: str = "measured"
    noise_q: float | tuple[float, ...] = 0.0
    noise_dq: float | tuple[float, ...] = 0.0
    noise_seed: int = 0

    def __post_init__(self) -> None:
        if not (_whole(self.delay) and self.delay >= 0):
            raise OptionError("sensor.delay", self.delay, "an integer >= 0 (control periods)")
        for key, allowed in (("q_resolution", ">= 0 (rad), one value or one per joint"),
                             ("noise_q", ">= 0 (a standard deviation), one value or one per joint"),
                             ("noise_dq", ">= 0 (a standard deviation), one value or one per joint")):
            object.__setattr__(self, key, _one_or_many(f"sensor.{key}", getattr(self, key), allowed))
        if not (_whole(self.noise_seed) and self.noise_seed >= 0):
            raise OptionError("sim.noise_seed", self.noise_seed, "an integer >= 0")
        if self.velocity in OLD_VELOCITIES:
            raise OptionError("sensor.velocity", self.velocity, f"one of {list(VELOCITIES)}",
                              reason=f"is the older spelling of {OLD_VELOCITIES[self.velocity]}")
        if self.velocity not in VELOCITIES:
            raise OptionError("sensor.velocity", self.velocity, f"one of {list(VELOCITIES)}")
        if _some_positive(self.noise_dq) and self.velocity == "none":
            raise OptionError("sensor.noise_dq", self.noise_dq, "0 with sensor.velocity = 'none'",
                              reason="is noise on a velocity signal the sensor does not have")

    def check_joints(self, n: int) -> None:
        """Refuse a per-joint setting that does not have n values (naming its key)."""
        for key in ("q_resolution", "noise_q", "noise_dq"):
            value = getattr(self, key)
            if isinstance(value, tuple) and len(value) != n:
                raise OptionError(f"sensor.{key}", list(value), f"one value or {n} (one per joint)")

    def resolution(self, n: int) -> np.ndarray:
        """The encoder step of each of n joints (0: exact)."""
        if isinstance(self.q_resolution, float):  # one value: no per-joint checks (every run builds this)
            return np.full(n, self.q_resolution)
        return per_joint("sensor.q_resolution", self.q_resolution, n)

    def noise_std(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The white noise's standard deviations on q and on dq, per joint."""
        return per_joint("sensor.noise_q", self.noise_q, n), per_joint("sensor.noise_dq", self.noise_dq, n)

    @property
    def noisy(self) -> bool:
        return _some_positive(self.noise_q) or _some_positive(self.noise_dq)

    @property
    def exact(self) -> bool:
        """The sensor gives the true (q, dq), perhaps plus white noise."""
        return self.delay == 0 and not _some_positive(self.q_resolution) and self.velocity == "measured"

    def measurement_variance(self, n: int) -> np.ndarray:
        """The variance of the measured q of each joint: the encoder's step as uniform noise, plus
        the white noise."""
        # one value stays a float (every run builds this): the per-joint checks only for lists
        res = self.q_resolution if isinstance(self.q_resolution, float) else self.resolution(n)
        noise_q = self.noise_q if isinstance(self.noise_q, float) else per_joint("sensor.noise_q", self.noise_q, n)
        return np.broadcast_to(res ** 2 / 12.0 + noise_q ** 2, (n,)).copy()


@dataclass(frozen=True)
class RunSpec:
    """The settings of one run, by concern: the simulation's (below), the ``actuator``
    ([`ActuatorSpec`][fosmc.scenario.ActuatorSpec]), the ``sensor`` ([`SensorSpec`][fosmc.scenario.SensorSpec]) and
    the controller's state ``estimator`` ([`fosmc.estimator.EstimatorSpec`][fosmc.estimator.EstimatorSpec]).

    plant_dt: the plant's integration step (s, config key ``sim.dt``); control_dt: the
    controller's period (``sim.control_dt``), an integer multiple of plant_dt (None: plant_dt;
    always a number once built); t_final: horizon (s); q0, dq0: initial state.
    max_abs_state, max_abs_torque: a run whose |q|, |dq| or |tau| exceed these (or turn
    non-finite) stops with [`DivergenceError`][fosmc.errors.DivergenceError].
    disturbance_hold: ``stage`` (tau_d at the RK4 stage times), ``step`` (tau_d(t_k) held over
    the step, what a MuJoCo plant does) or ``auto`` (the plant's first supported hold).
    log_every: keep every log_every-th sample (and the last) in the result; the metrics still
    see every sample (`fosmc.result.Result.full`).
    """

    plant_dt: float
    t_final: float
    q0: tuple[float, ...]
    dq0: tuple[float, ...]
    max_abs_state: float = 1e4
    max_abs_torque: float = 1e9
    disturbance_hold: str = "auto"
    log_every: int = 1
    control_dt: float | None = None
    actuator: ActuatorSpec = ActuatorSpec()
    sensor: SensorSpec = SensorSpec()
    estimator: EstimatorSpec = EstimatorSpec()
    faults: tuple = ()  # fosmc.faults.FaultSpec, in the config's order
    detection: Any = None  # fosmc.detection.DetectionSpec: the momentum observer over the run (None: none)
    frame: str | None = None  # metrics.frame: the plant's frame whose position is logged (fosmc.task)

    def __post_init__(self) -> None:
        for name, v in (("sim.dt", self.plant_dt), ("sim.t_final", self.t_final), ("sim.max_abs_state", self.max_abs_state),
                        ("sim.max_abs_torque", self.max_abs_torque)):
            if not (isinstance(v, (int, float)) and v > 0 and (math.isfinite(v) or name.startswith("sim.max"))):
                raise OptionError(name, v, "> 0")
        if not (_whole(self.log_every) and self.log_every >= 1):
            raise OptionError("sim.log_every", self.log_every, "an integer >= 1")
        if self.control_dt is not None:
            c = self.control_dt
            if not (isinstance(c, (int, float)) and math.isfinite(c) and steps_per_period(c, self.plant_dt)):
                raise OptionError("sim.control_dt", c, f"an integer multiple of sim.dt = {self.plant_dt:g} s",
                                  reason=f"is not an integer multiple (>= 1) of sim.dt = {self.plant_dt:g} s: the "
                                         "plant integrates whole steps per control period")
        for name, value, kind in (("actuator", self.actuator, ActuatorSpec), ("sensor", self.sensor, SensorSpec),
                                  ("estimator", self.estimator, EstimatorSpec)):
            if not isinstance(value, kind):
                raise OptionError(name, value, f"a {kind.__name__}")
        if self.sensor.velocity == "none" and self.estimator.kind == "none":
            raise OptionError("estimator.kind", "none", "one of 'difference', 'kalman', 'eso', 'levant'",
                              reason="leaves the law without a velocity: sensor.velocity = 'none' gives q only")
        if self.disturbance_hold not in HOLDS:
            raise OptionError("disturbance.hold", self.disturbance_hold, f"one of {HOLDS}")
        object.__setattr__(self, "control_dt", self.plant_dt if self.control_dt is None else float(self.control_dt))
        object.__setattr__(self, "q0", tuple(float(v) for v in self.q0))
        object.__setattr__(self, "dq0", tuple(float(v) for v in self.dq0))
        self.sensor.check_joints(len(self.q0))
        n = len(self.q0)
        if isinstance(self.actuator.lag, tuple) and len(self.actuator.lag) != n:
            raise OptionError("actuator.lag", list(self.actuator.lag), f"one value or {n} (one per joint)")
        object.__setattr__(self, "faults", tuple(self.faults))
        if self.faults:
            self.fault_table(n)  # every fault's joint exists
        if self.detection is not None:
            if self.log_every > 1:
                raise OptionError("sim.log_every", self.log_every, "1 with [detection]",
                                  reason="keeps every log_every-th sample, and the momentum observer ([detection]) "
                                         "reads every sample: set sim.log_every = 1")
            for key in ("gain", "threshold"):
                self.detection.per_joint(key, n)

    @property
    def actuated(self) -> bool:
        """Faults or a lag stand between the boxed torque and the plant (fosmc.faults)."""
        return bool(self.faults) or self.actuator.lagged

    def fault_table(self, n: int) -> np.ndarray:
        """The faults as the loop reads them (fosmc.faults.fault_table)."""
        if not self.faults:  # every run asks: no import, no sort, no allocation
            return _NO_FAULTS
        from .faults import fault_table

        return fault_table(self.faults, self.control_dt, n)

    def actuator_state(self, n: int) -> np.ndarray:
        """The actuator's vector at the start of a run (fosmc.engines.bundles.actuator_state;
        empty when nothing reads it: no faults, no lag)."""
        if not self.actuated:
            return _NO_ACTUATOR
        from .engines.bundles import actuator_state
        from .faults import lock_samples

        return actuator_state(self.actuator.lags(n), self.plant_dt, lock_samples(self.faults, self.control_dt, n))

    @property
    def control_every(self) -> int:
        """m: plant integration steps per control period."""
        return steps_per_period(self.control_dt, self.plant_dt)

    @property
    def steps(self) -> int:
        """N: the run has control samples t_k = k control_dt for k = 0 .. N."""
        return int(round(self.t_final / self.control_dt))

    def loop_params(self) -> np.ndarray:
        """The loop's settings, the vector ``lp`` (layout
        [`fosmc.engines.bundles.LoopParam`][fosmc.engines.bundles.LoopParam])."""
        from .engines.bundles import loop_params  # not at import: reading a config imports no engine

        return loop_params(self.control_dt, self.sensor, self.estimator, len(self.q0), rate_limit=self.actuator.rate_limit,
                           max_abs_state=self.max_abs_state, max_abs_torque=self.max_abs_torque)

    def loop_state(self, n: int) -> np.ndarray:
        """The loop's own state, carried across chunks (`fosmc.engines.bundles.loop_state`)."""
        from .engines.bundles import loop_state

        return loop_state(n, self.sensor.delay)


@dataclass(frozen=True)
class Scenario:
    """Everything one run needs: plant (the true dynamics), controller (built on its nominal
    model), reference, disturbance and the run's settings (``spec``); ``config`` is the config it was
    built from, if any (recorded in the result)."""

    plant: Any
    controller: Any
    reference: Any
    disturbance: Any
    spec: RunSpec
    config: Any = field(default=None, repr=False)
    notes: tuple[str, ...] = ()  # warnings issued while it was built (the reference outside the model's limits)

    @property
    def true_model(self) -> Any:
        return self.plant.model
