"""Frozen, validated run configurations, loaded from TOML: the only place that speaks dotted
keys (``controller.beta``) and turns lower-level errors into a [`ConfigError`][fosmc.errors.ConfigError]
naming the key. It imports nothing that builds or runs a simulation (nor numba).

Unknown keys are rejected. Built-in configs (``paper``, ...) live in ``fosmc/configs/*.toml``
and are addressed by name wherever a path is accepted.

One flat ``[controller]`` table serves every ``controller.kind``: each control law reads the
keys it needs through its own ``from_config`` ([`fosmc.controllers.registry`][fosmc.controllers.registry]). A key no law
reads is an error; a key the chosen law does not read, given a value other than its default,
is a [`ConfigWarning`][fosmc.errors.ConfigWarning] naming the key and the law (switching
``controller.kind`` on a config written for another law works, and says what no longer
applies). The validated table holds every key the chosen law reads, defaults filled in, plus the
other keys as given.
"""

from __future__ import annotations

import copy
import functools
import tomllib
import warnings
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Callable, Literal

import tomli_w
from pydantic import AllowInfNan, BaseModel, ConfigDict, Field, Strict, ValidationError, model_validator

from .controllers import registry
from .controllers.keys import ControllerKeys
from .errors import ConfigError, ConfigWarning, OptionError
from .estimator import KINDS as ESTIMATOR_KINDS
from .estimator import EstimatorSpec
from .scenario import steps_per_period

# Strict scalar types: a quoted number is not a number, true is not 1, and every number is
# finite (``Bound`` alone may be ``inf``: a divergence bound that never trips). An integer is a
# valid float.
Num = Annotated[float, Strict(), AllowInfNan(False)]
Bound = Annotated[float, Strict()]
Int = Annotated[int, Strict()]
Str = Annotated[str, Strict()]
Bool = Annotated[bool, Strict()]
Pos = Annotated[float, Strict(), AllowInfNan(False), Field(gt=0)]
NonNeg = Annotated[float, Strict(), AllowInfNan(False), Field(ge=0)]
MIN_STEPS = 10  # a run shorter than this many steps measures nothing


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    def notes(self) -> tuple[str, ...]:
        """What this table is warned about (keys that have no effect), given once per load by
        [`config_from_dict`][fosmc.config.config_from_dict] and [`load_config`][fosmc.config.load_config]."""
        return ()


class SimConfig(_Strict):
    dt: Num = Field(1e-4, gt=0, description="control and integration step (s)")
    t_final: Num = Field(10.0, gt=0, description="horizon (s)")
    max_abs_state: Bound = Field(1e4, gt=0, allow_inf_nan=True, description="divergence bound on |q| and |dq|")
    max_abs_torque: Bound = Field(1e9, gt=0, allow_inf_nan=True, description="divergence bound on |tau|")
    noise_q: Num = Field(0.0, ge=0, description="older spelling of sensor.noise_q (still read)")
    noise_dq: Num = Field(0.0, ge=0, description="older spelling of sensor.noise_dq (still read)")
    noise_seed: Int | None = Field(None, ge=0, description="seed of the measurement noise; default: the config's seed "
                                   "(a study gives each run its own)")
    log_every: Int = Field(1, ge=1, description="keep every log_every-th sample in the result (metrics use all)")
    control_dt: Num | None = Field(None, gt=0, description="the controller's period (s), an integer multiple of "
                                   "sim.dt; default sim.dt")

    @model_validator(mode="after")
    def _enough_steps(self) -> "SimConfig":
        period, key = (self.dt, "sim.dt") if self.control_dt is None else (self.control_dt, "sim.control_dt")
        if self.control_dt is not None and steps_per_period(self.control_dt, self.dt) is None:
            raise ConfigError(f"sim.control_dt = {self.control_dt!r} must be an integer multiple of sim.dt = "
                              f"{self.dt!r} (>= it): the plant integrates whole steps per control period")
        steps = round(self.t_final / period)
        if steps < MIN_STEPS:
            raise ConfigError(f"sim.t_final = {self.t_final!r} with {key} = {period!r} is {steps} step(s): a run needs "
                              f"at least {MIN_STEPS} (t_final >= {MIN_STEPS} {key.split('.')[1]})")
        return self


class ActuatorConfig(_Strict):
    """The actuator between the law and the plant."""

    torque_limit: Pos | list[Pos] | Literal["model"] | None = Field(
        None, description="|tau_i| <= limit (N m): one value, one per joint, or 'model' (the URDF's <limit effort>, "
        "the MJCF's actuator ctrlrange x gear / forcerange / joint actuatorfrcrange); the law's command is logged as "
        "tau_cmd")
    rate_limit: Pos | None = Field(None, description="|tau_k - tau_(k-1)| <= rate_limit * control_dt per joint "
                                   "(N m/s), from tau = 0 before the first sample")
    lag: NonNeg | list[NonNeg] = Field(0.0, description="the motor's first-order lag T (s) between the boxed torque "
                                       "and the delivered one, T dy/dt = tau - y from y = 0, integrated exactly; one "
                                       "value or one per joint; 0: none")


class DetectionConfig(_Strict):
    """``[detection]`` (fosmc.detection): a generalized-momentum observer on the controller's
    model and its alarm rule; on when ``threshold`` is given."""

    threshold: Pos | list[Pos] | None = Field(None, description="alarm when |residual| exceeds it (N m or N), one "
                                              "value or one per joint; none: no observer")
    gain: Pos | list[Pos] = Field(50.0, description="the observer's gain K_O (1/s): the residual follows the "
                                  "unexplained torque through a first-order lag of this rate")
    persistence: NonNeg = Field(0.0, description="the residual must stay above the threshold this long (s) to alarm")

    def spec(self):
        if self.threshold is None:
            return None
        from .detection import DetectionSpec

        return DetectionSpec(gain=_tupled(self.gain), threshold=_tupled(self.threshold), persistence=self.persistence)


def _tupled(value):
    return tuple(value) if isinstance(value, list) else value


class FaultConfig(_Strict):
    """One ``[[fault]]`` table (fosmc.faults): from ``time`` on, the joint's actuator delivers
    ``factor`` x its torque (effectiveness), adds ``value`` (bias), or the joint locks."""

    kind: Literal["effectiveness", "bias", "lock"] = Field(description="effectiveness, bias or lock")
    joint: Str | Int = Field(description="a joint name, or its 1-based position in the model's joint order")
    time: NonNeg = Field(description="when the fault starts (s; at the first control sample at or after it)")
    factor: Num | None = Field(None, ge=0, le=1, description="effectiveness: the fraction of the torque delivered")
    value: Num | None = Field(None, description="bias: the torque added to what the actuator delivers (N m or N)")

    @model_validator(mode="after")
    def _keys_of_kind(self) -> "FaultConfig":
        wanted = {"effectiveness": "factor", "bias": "value"}.get(self.kind)
        for key in ("factor", "value"):
            given = getattr(self, key) is not None
            if given and key != wanted:
                takes = f"it takes {wanted}" if wanted else "it takes no value"
                raise ValueError(f"{key} does not apply to kind = {self.kind!r} ({takes})")
            if not given and key == wanted:
                raise ValueError(f"kind = {self.kind!r} needs {key}")
        return self


def _largest(value: float | list[float]) -> float:
    """The largest of a setting given as one value or one per joint."""
    return max(value, default=0.0) if isinstance(value, list) else value


class SensorConfig(_Strict):
    """What the hardware gives the controller: the true state through delay, quantisation and
    noise, with or without a velocity signal (the logs keep the true state)."""

    delay: Int = Field(0, ge=0, description="whole control periods between measurement and actuation")
    q_resolution: NonNeg | list[NonNeg] = Field(0.0, description="encoder step (rad or m): q is rounded to a "
                                                "multiple of it (0: exact), one value or one per joint; 2^16 counts per "
                                                "revolution is 2 pi / 65536 = 9.587e-5")
    velocity: Literal["measured", "none", "true", "difference"] = Field(
        "measured", description="'measured': the sensor gives dq; 'none': q only, dq comes from the [estimator] "
        "('true' and 'difference' are older spellings: 'measured', and 'none' with estimator.kind = 'difference')")
    velocity_cutoff: Pos | None = Field(None, description="older spelling of estimator.cutoff (with velocity = "
                                        "'difference')")
    noise_q: NonNeg | list[NonNeg] = Field(0.0, description="std of the white noise on measured q (rad), before "
                                           "quantisation; one value or one per joint")
    noise_dq: NonNeg | list[NonNeg] = Field(0.0, description="std of the white noise on measured dq (rad/s; velocity "
                                            "= 'measured'); one value or one per joint")

    @model_validator(mode="after")
    def _cutoff_needs_difference(self) -> "SensorConfig":
        if self.velocity_cutoff is not None and self.velocity != "difference":
            raise ConfigError("sensor.velocity_cutoff is the older spelling of estimator.cutoff (the difference "
                              "estimator's low-pass): give estimator.cutoff")
        if _largest(self.noise_dq) > 0 and self.velocity in ("difference", "none"):
            raise ConfigError(f"sensor.noise_dq is noise on a measured velocity; with sensor.velocity = "
                              f"{self.velocity!r} the sensor has none (use sensor.noise_q)")
        return self

    @property
    def velocity_signal(self) -> str:
        """sensor.velocity in its current spelling ('measured' or 'none')."""
        return {"true": "measured", "difference": "none"}.get(self.velocity, self.velocity)


class EstimatorConfig(_Strict):
    """The controller's state estimator (fosmc.estimator): what the law reads as q and dq."""

    kind: Literal[ESTIMATOR_KINDS] = Field("none", description="none (the sensor as it is), difference, kalman, "
                                           "eso or levant")
    cutoff: Pos | None = Field(None, description="difference: first-order low-pass on the differenced q (Hz)")
    accel_noise: Pos | None = Field(None, description="kalman, eso: the model's acceleration error, std per "
                                    "control period (rad/s^2)")
    disturbance_noise: Pos | None = Field(None, description="eso: the rate of change of the lumped acceleration "
                                          "disturbance, std (rad/s^3)")
    lipschitz: Pos | None = Field(None, description="levant: a bound on the third derivative of q (rad/s^3)")
    predict_delay: Bool = Field(False, description="carry the estimate over sensor.delay with the nominal model")

    @model_validator(mode="after")
    def _keys_of_kind(self) -> "EstimatorConfig":
        try:
            self.spec()
        except OptionError as err:
            raise ConfigError(str(err)) from None
        return self

    def spec(self) -> EstimatorSpec:
        return EstimatorSpec(kind=self.kind, cutoff=self.cutoff,
                             accel_noise=self.accel_noise, disturbance_noise=self.disturbance_noise,
                             lipschitz=self.lipschitz, predict_delay=self.predict_delay)


class PlantConfig(_Strict):
    kind: Literal["two_link", "pinocchio", "mujoco"] = "two_link"
    model: Str | None = Field(None, description="URDF (pinocchio) or MJCF (mujoco) path, relative to the config file")
    nominal_model: Str | None = Field(None, description="the controller's model if not plant.model (.urdf or .xml)")
    gravity: tuple[Num, Num, Num] | None = Field(None, description="world gravity (m/s^2, 3 numbers); default: "
                                                 "Pinocchio's / the MJCF's (two_link uses plant.g)")
    contacts: Bool = Field(False, description="keep MuJoCo contacts enabled")
    locked_joints: dict[str, float] | list[Str] = Field(
        default_factory=dict, description="URDF/MJCF joints frozen at a position, in the plant and the nominal model: "
                                          "{ name = rad or m }, or a list of names (each at 0, or at its nearer limit "
                                          "when 0 is outside them); naming either joint of a URDF <mimic> pair freezes "
                                          "both; the other joints are the ones configs and results list")
    dynamics: Literal["compiled", "engine"] = Field(
        "compiled", description="URDF/MJCF models: 'compiled' runs fosmc's compiled tree dynamics (the compiled loop "
                                "for a URDF plant), 'engine' calls Pinocchio/MuJoCo from Python")
    model_friction: Bool = Field(False, description="URDF models: read each joint's <dynamics damping friction> "
                                 "as viscous and Coulomb friction of the plant and of the controller's model "
                                 "(uncertainty.* and controller.nominal_* add to it)")
    # the paper's closed-form arm (kind = "two_link"): Table 2 with the true masses m^ (the
    # defaults of fosmc.models.TwoLinkArm; a test keeps both equal)
    masses: tuple[Pos, Pos] = (0.5, 1.5)
    l1: NonNeg = 1.0
    r1: NonNeg = 0.5
    r2: NonNeg = 0.85
    J1: Pos = 5.0
    J2: Pos = 5.0
    g: NonNeg = 9.8
    m11: Literal["corrected", "printed"] = "corrected"

    @model_validator(mode="after")
    def _gravity_applies(self) -> "PlantConfig":
        if self.kind == "two_link" and self.locked_joints:
            raise ValueError("plant.locked_joints applies to URDF/MJCF models (plant.kind = 'pinocchio' or 'mujoco'), "
                             "not to the closed-form two_link arm")
        return self

    def notes(self) -> tuple[str, ...]:
        if self.kind == "two_link" and self.gravity is not None:
            return ("plant.gravity has no effect on the closed-form two_link arm (it uses plant.g)",)
        return ()


SHARED_CONTROLLER_KEYS = ("kind", "nominal_masses", "nominal_viscous", "nominal_coulomb", "nominal_coulomb_smoothing")
NOMINAL_FRICTION_KEYS = SHARED_CONTROLLER_KEYS[2:]


class ControllerConfig(BaseModel):
    """``kind`` (a registered law), ``nominal_masses`` (the controller's two-link model, for
    ``plant.kind = "two_link"``), the friction of the controller's model (``nominal_viscous``,
    ``nominal_coulomb``, ``nominal_coulomb_smoothing``: every law that uses the nominal bias feeds
    it forward) and the law keys, read by the chosen law (module docstring)."""

    model_config = ConfigDict(extra="allow", frozen=True)
    kind: Str = "afoifxtsm"
    nominal_masses: tuple[Pos, Pos] = (0.4, 1.2)
    nominal_viscous: NonNeg | list[NonNeg] = Field(0.0, description="viscous friction of the controller's model "
                                                   "(N m s/rad), one or per joint")
    nominal_coulomb: NonNeg | list[NonNeg] = Field(0.0, description="Coulomb friction of the controller's model "
                                                   "(N m), one or per joint")
    nominal_coulomb_smoothing: NonNeg | list[NonNeg] = Field(0.0, description="eps (rad/s) of its smooth Coulomb "
                                                             "model fc tanh(dq / eps); 0: fc sign(dq)")

    @model_validator(mode="wrap")
    @classmethod
    def _read_by_the_law(cls, data: Any, handler) -> Any:
        if not isinstance(data, dict):
            return handler(data)
        resolved, message = resolve_controller(data)
        table = handler(resolved)
        table.__dict__["_ignored"] = message  # what resolving it again would give (asked for at every run)
        return table

    def ignored(self) -> str | None:
        """The warning for keys the chosen law does not read (None when there are none)."""
        return self._ignored

    @functools.cached_property
    def _ignored(self) -> str | None:  # the table is frozen: resolved once
        return resolve_controller(self.model_dump())[1]

    def notes(self) -> tuple[str, ...]:
        message = self.ignored()
        return (message,) if message else ()


def resolve_controller(table: dict[str, Any], *, warn: bool = True) -> tuple[dict[str, Any], Any]:
    """The ``[controller]`` table as the chosen law reads it: (every key the law reads, with
    defaults, then the other given keys; the ignored-keys warning or None). ``warn=False``:
    the list of given keys the law does not read, set to other than their defaults, instead of
    the warning. A table of plain values (what TOML gives) is resolved once per process and
    registry state (a study's runs share a few tables; resolving one was a tenth of a short run)."""
    if all(plain(v) for v in table.values()):
        resolved, message = _resolved_once(_TableKey(table), registry.registered(), warn)
        return {k: _copied(v) for k, v in resolved.items()}, _copied(message)
    return _resolve(dict(table), warn)


def _copied(value: Any) -> Any:
    """TOML data (tables, lists and plain values) with its tables and lists new: what deepcopy
    gives, at a tenth of its cost."""
    if isinstance(value, dict):
        return {k: _copied(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_copied(v) for v in value]
    if isinstance(value, tuple):
        return tuple(_copied(v) for v in value)
    return value


def plain(value: Any) -> bool:
    """A value whose repr is its identity (None, str, int, float, bool, and lists or tuples of
    them): what a TOML or JSON config holds, and what a cache may key by its repr."""
    if isinstance(value, (list, tuple)):
        return all(plain(v) for v in value)
    return value is None or type(value) in (str, int, float, bool)


class _TableKey:
    """A table of plain values as a cache key (its repr tells 1 from 1.0, true from 1, a list
    from a tuple, and the keys' order, all of which the resolved table keeps)."""

    __slots__ = ("table", "text")

    def __init__(self, table: dict[str, Any]):
        self.table, self.text = dict(table), repr(table)

    def __hash__(self) -> int:
        return hash(self.text)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, _TableKey) and self.text == other.text


@functools.lru_cache(maxsize=64)
def _resolved_once(key: _TableKey, laws: tuple, warn: bool) -> tuple[dict[str, Any], Any]:
    return _resolve(_copied(key.table), warn)


def _resolve(table: dict[str, Any], warn: bool) -> tuple[dict[str, Any], Any]:
    kind = table.get("kind", "afoifxtsm")
    if not isinstance(kind, str):
        raise ConfigError(f"controller.kind = {kind!r}: expected the name of a control law ({', '.join(registry.kinds())})")
    law = registry.get(kind)
    known = registry.all_keys()
    unknown = [k for k in table if k not in known and k not in SHARED_CONTROLLER_KEYS]
    if unknown:
        allowed = ", ".join(sorted([*known, *SHARED_CONTROLLER_KEYS]))
        raise ConfigError("; ".join(f"controller.{k}: unknown key (allowed here: {allowed})" for k in unknown))
    law_table = {k: v for k, v in table.items() if k not in SHARED_CONTROLLER_KEYS}
    reader = ControllerKeys(law_table)
    law.from_config(reader)
    resolved = {k: table[k] for k in SHARED_CONTROLLER_KEYS if k in table}
    resolved["kind"] = kind
    resolved.update(reader.read)
    unread = {k: v for k, v in law_table.items() if k not in reader.read}
    resolved.update(unread)
    changed = [k for k, v in unread.items() if not _same(v, known[k])]
    if not warn:
        return resolved, changed
    message = None
    if changed:
        listed = ", ".join(f"controller.{k} = {unread[k]!r}" for k in changed)
        message = (f"controller.kind = {kind!r} ({law.label or law.__name__}) does not read {listed}: "
                   f"{'this key has' if len(changed) == 1 else 'these keys have'} no effect on the run")
    return resolved, message


def _same(value: Any, default: Any) -> bool:
    """Equal as config values (1 and 1.0 are; true and 1 are not)."""
    if isinstance(value, (list, tuple)) and isinstance(default, (list, tuple)):
        return len(value) == len(default) and all(_same(a, b) for a, b in zip(value, default))
    if isinstance(value, bool) or isinstance(default, bool):
        return value is default
    return value == default


class ReferenceConfig(_Strict):
    kind: Literal["paper", "constant", "sinusoid", "quintic", "waypoints", "file"] = "paper"
    times: list[Num] | None = Field(None, description="waypoints: their times (s), increasing")
    positions: list[list[Num]] | None = Field(None, description="waypoints: one row of joint positions per time")
    max_velocity: Num | list[Num] | None = Field(None, description="waypoints without times: the velocity limit "
                                                 "(one value or one per joint; default: the model's)")
    max_acceleration: Num | list[Num] | None = Field(None, description="waypoints without times: the acceleration "
                                                     "limit (one value or one per joint)")
    max_jerk: Num | list[Num] | None = Field(None, description="waypoints without times: the jerk limit (one value "
                                             "or one per joint)")
    path: Str | None = Field(None, description="file: a CSV (t, q1..qn[, dq1..dqn[, ddq1..ddqn]]) or a result.npz, "
                             "relative to the config file")
    value: list[Num] | None = None
    offset: list[Num] | None = None
    amplitude: list[Num] | None = None
    frequency: list[Num] | None = None
    phase: list[Num] | None = None
    start: list[Num] | None = None
    goal: list[Num] | None = None
    t0: NonNeg = 0.0
    duration: Pos = 1.0


class DisturbanceConfig(_Strict):
    kind: Literal["paper", "none", "constant", "sinusoid"] = "paper"
    hold: Literal["auto", "stage", "step"] = "auto"
    value: list[Num] | None = None
    offset: list[Num] | None = None
    amplitude: list[Num] | None = None
    frequency: list[Num] | None = None
    phase: list[Num] | None = None
    step: list[Num] | None = Field(None, description="a step added to tau_d from step_time on (N m, one per joint)")
    step_time: NonNeg | None = Field(None, description="when disturbance.step starts (s)")


class UncertaintyConfig(_Strict):
    """How the plant differs from the controller's model (fosmc.models.uncertainty)."""

    seed: Int | None = Field(None, ge=0, description="perturbation seed; default: the config's seed")
    mass: Num = Field(0.0, ge=0, lt=1, description="relative half-width of the per-link mass factor")
    inertia: Num = Field(0.0, ge=0, lt=1, description="relative half-width of the per-link inertia factor")
    com: NonNeg = Field(0.0, description="half-width of the per-axis centre-of-mass shift (m)")
    mass_scale: Pos | list[Pos] = Field(1.0, description="fixed mass factor, one or per link")
    inertia_scale: Pos | list[Pos] = Field(1.0, description="fixed rotational-inertia factor, one or per link")
    payload_mass: NonNeg = Field(0.0, description="payload fused with the last link (kg)")
    payload_com: tuple[Num, Num, Num] = (0.0, 0.0, 0.0)
    payload_inertia: tuple[NonNeg, NonNeg, NonNeg] = (0.0, 0.0, 0.0)
    viscous: NonNeg | list[NonNeg] = Field(0.0, description="plant-only viscous friction, one or per joint")
    coulomb: NonNeg | list[NonNeg] = Field(0.0, description="plant-only Coulomb friction, one or per joint")
    coulomb_smoothing: NonNeg | list[NonNeg] = Field(0.0, description="velocity scale eps (rad/s) of the smooth "
                                                     "Coulomb model coulomb tanh(dq / eps), one or per joint; 0: "
                                                     "coulomb sign(dq)")


class InitialConfig(_Strict):
    q0: list[Num] = Field([0.5, 2.0], min_length=1)
    dq0: list[Num] = Field([0.0, 0.0], min_length=1)


DEFAULT_TRANSIENT = 1.0  # s


class MetricsConfig(_Strict):
    settle_threshold: Pos = 1e-3
    transient: NonNeg = Field(DEFAULT_TRANSIENT, description="seconds left out of the after-transient metrics "
                              "(chattering, steady peak torque); one chosen must be shorter than sim.t_final")
    frame: Str | None = Field(None, description="a URDF link (or joint frame) or MJCF body: its position by forward "
                              "kinematics is logged, with task_rms and task_max in summary.json")


class Config(_Strict):
    name: Str = "custom"
    description: Str = ""
    seed: Int = Field(0, ge=0, description="seeds the uncertainty draws and the measurement noise")
    sim: SimConfig = SimConfig()
    plant: PlantConfig = PlantConfig()
    actuator: ActuatorConfig = ActuatorConfig()
    sensor: SensorConfig = SensorConfig()
    estimator: EstimatorConfig = EstimatorConfig()
    controller: ControllerConfig = Field(default_factory=ControllerConfig)
    reference: ReferenceConfig = ReferenceConfig()
    disturbance: DisturbanceConfig = DisturbanceConfig()
    uncertainty: UncertaintyConfig = UncertaintyConfig()
    initial: InitialConfig = InitialConfig()
    metrics: MetricsConfig = MetricsConfig()
    detection: DetectionConfig = DetectionConfig()
    fault: list[FaultConfig] = Field(default_factory=list, description="[[fault]] tables: actuator and joint "
                                     "faults as timed events (fosmc.faults)")

    @model_validator(mode="after")
    def _transient_inside_the_run(self) -> "Config":
        # only a transient someone chose: with the default (1 s) a short run (a test, a saved
        # config replayed shorter) just has no after-transient metrics (None)
        if self.metrics.transient != DEFAULT_TRANSIENT and self.metrics.transient >= self.sim.t_final:
            raise ConfigError(f"metrics.transient = {self.metrics.transient!r} is not shorter than sim.t_final = "
                              f"{self.sim.t_final!r}: the metrics after the transient would have no samples")
        return self

    @model_validator(mode="after")
    def _one_noise_spelling(self) -> "Config":
        for key in ("noise_q", "noise_dq"):
            old, new = getattr(self.sim, key), getattr(self.sensor, key)
            if old and new and old != new:
                raise ConfigError(f"sim.{key} = {old!r} and sensor.{key} = {new!r}: sim.{key} is the older "
                                  f"spelling of sensor.{key}; give one")
        return self

    def estimator_spec(self) -> EstimatorSpec:
        """[estimator], or what the older sensor.velocity = 'difference' (and sensor.velocity_cutoff) meant."""
        if self.sensor.velocity != "difference":
            return self.estimator.spec()
        if self.estimator.kind not in ("none", "difference"):
            raise ConfigError(f"sensor.velocity = 'difference' and estimator.kind = {self.estimator.kind!r}: "
                              "sensor.velocity = 'difference' is the older spelling of sensor.velocity = 'none' with "
                              "estimator.kind = 'difference'; give sensor.velocity = 'none'")
        if self.sensor.velocity_cutoff is not None and self.estimator.cutoff is not None:
            raise ConfigError("sensor.velocity_cutoff and estimator.cutoff: the first is the older spelling of the "
                              "second; give one")
        return EstimatorConfig(kind="difference", cutoff=self.estimator.cutoff or self.sensor.velocity_cutoff,
                               predict_delay=self.estimator.predict_delay).spec()

    def noise(self) -> tuple[float, float]:
        """The measurement noise (std on q, on dq), from sensor.* or the older sim.* keys."""
        return (self.sensor.noise_q or self.sim.noise_q, self.sensor.noise_dq or self.sim.noise_dq)

    def to_dict(self) -> dict[str, Any]:
        return self.model_dump(mode="json")

    def to_toml(self) -> str:
        data = _drop_none(self.to_dict())
        if not data.get("fault"):  # an empty array would block [[fault]] tables appended to the file
            data.pop("fault", None)
        return tomli_w.dumps(data)

    @property
    def warnings(self) -> tuple[str, ...]:
        """What this config was warned about when it was validated (keys that have no effect)."""
        message = self.controller.ignored()
        return (message,) if message else ()

    def notes(self) -> tuple[str, ...]:
        """Every table's warnings (keys that have no effect), in the tables' order."""
        return tuple(note for name in SECTIONS for note in getattr(self, name).notes())

    def with_overrides(self, overrides: dict[str, Any]) -> "Config":
        """This config with dotted-key ``overrides``: the tables they touch are validated again
        (from their saved form), the others reused."""
        return _announced(_overlay(self, lambda name: getattr(self, name).model_dump(mode="json") if name in SECTIONS
                                   else getattr(self, name), overrides))


SECTIONS = tuple(name for name, f in Config.model_fields.items()
                 if isinstance(f.annotation, type) and issubclass(f.annotation, BaseModel))
_ABSENT = object()


def _overlay(base: Config, tables: Callable[[str], Any], overrides: dict[str, Any]) -> Config:
    """``base`` with ``overrides`` applied to the data it was validated from (``tables(name)``:
    a top-level entry, or _ABSENT): the tables an override touches are validated again from that
    data, the others are ``base``'s own (already valid; the config-wide checks run again). The
    same Config and the same errors as validating the whole data with the overrides set (the
    caller gives the warnings, [`_announced`][fosmc.config._announced])."""
    touched = {key.split(".")[0] for key in overrides}
    data: dict[str, Any] = {}
    for name in Config.model_fields:
        value = tables(name)
        if value is _ABSENT:
            continue
        data[name] = getattr(base, name) if name in SECTIONS and name not in touched else _copied(value)
    for key, value in overrides.items():
        _set_dotted(data, key, value)
    return _validated(data)


def _drop_none(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _drop_none(v) for k, v in d.items() if v is not None and v != {}}
    if isinstance(d, list):  # the [[fault]] tables
        return [_drop_none(v) for v in d]
    return d


def _allowed_keys(model: type[BaseModel], loc: tuple) -> list[str]:
    for part in loc[:-1]:
        field = model.model_fields.get(str(part))
        ann = field.annotation if field else None
        if not (isinstance(ann, type) and issubclass(ann, BaseModel)):
            return []
        model = ann
    return sorted(model.model_fields)


_TYPE_ERRORS = ("float_type", "int_type", "list_type", "tuple_type", "bool_type", "string_type")


def _is_member_tag(part: Any) -> bool:
    """pydantic names the member of a union in the error location ('constrained-float',
    'list[constrained-float]'); config keys never hold '-' or '['."""
    return isinstance(part, str) and ("-" in part or "[" in part)


def _useful_errors(errors: list[dict]) -> list[dict]:
    """For a value that matched no member of a union (``mass_scale``: a number or a list), the
    member errors that are about the value, not about it having the other member's type."""
    groups: dict[str, list[dict]] = {}
    for e in errors:
        head = dotted(tuple(p for p in e["loc"] if not isinstance(p, int)))
        groups.setdefault(head, []).append(e)
    out = []
    for group in groups.values():
        if any(_is_member_tag(p) for e in group for p in e["loc"]):
            specific = [e for e in group if e["type"] not in _TYPE_ERRORS]
            group = specific or group[:1]
        out.extend(group)
    return out


def _format_validation(err: ValidationError) -> str:
    lines = []
    for e in _useful_errors(err.errors()):
        if isinstance(e.get("ctx", {}).get("error"), ConfigError):  # raised by a law's reading of its keys
            lines.append(str(e["ctx"]["error"]))
            continue
        key = dotted(e["loc"])
        if e["type"] == "extra_forbidden":
            allowed = ", ".join(_allowed_keys(Config, e["loc"]))
            lines.append(f"{key}: unknown key (allowed here: {allowed})")
        else:
            lines.append(f"{key} = {e.get('input')!r}: {e['msg']}")
    return "; ".join(lines)


def dotted(loc: tuple) -> str:
    """A pydantic error location as a config key: ``plant.masses[0]``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif _is_member_tag(part):
            continue
        else:
            out += ("." if out else "") + str(part)
    return out


def config_from_dict(data: dict[str, Any]) -> Config:
    """Validate a nested dict (as read from TOML) into a Config; raises ConfigError; warns
    (ConfigWarning) about keys that have no effect ([`Config.notes`][fosmc.config.Config.notes])."""
    return _announced(_validated(data))


def _announced(cfg: Config, stacklevel: int = 3) -> Config:
    """``cfg``, after warning about its keys that have no effect (at the caller of the public
    function that loaded it: ``stacklevel`` counts the frames up to it)."""
    for note in cfg.notes():
        warnings.warn(note, ConfigWarning, stacklevel=stacklevel)
    return cfg


def _validated(data: dict[str, Any]) -> Config:
    try:
        cfg = Config.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_format_validation(err)) from None
    if cfg.plant.kind != "two_link" and not cfg.plant.model:
        raise ConfigError(f"plant.model is required for plant.kind = {cfg.plant.kind!r} "
                          f"(a {'URDF' if cfg.plant.kind == 'pinocchio' else 'MJCF'} path)")
    return cfg


def _set_dotted(data: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    node = data
    for p in parts[:-1]:
        if p not in node or not isinstance(node[p], dict):
            if p in node:
                raise ConfigError(f"{key}: {p} is not a table")
            node[p] = {}
        node = node[p]
    node[parts[-1]] = value


def parse_override(item: str) -> tuple[str, Any]:
    """``KEY=VALUE`` with VALUE parsed as a TOML value (bare words are taken as strings)."""
    if "=" not in item:
        raise ConfigError(f"--set {item!r}: expected KEY=VALUE, e.g. controller.beta=0.9")
    key, raw = item.split("=", 1)
    key, raw = key.strip(), raw.strip()
    if not key:
        raise ConfigError(f"--set {item!r}: empty key")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def builtin_names() -> list[str]:
    return list(_builtin_names())


@functools.cache
def _builtin_names() -> tuple[str, ...]:  # the installed package's files: listed and read once per process
    return tuple(sorted(p.name[:-5] for p in resources.files("fosmc.configs").iterdir() if p.name.endswith(".toml")))


@functools.cache
def _builtin_text(name: str) -> str:
    return resources.files("fosmc.configs").joinpath(f"{name}.toml").read_text()


def read_toml(source: str | Path, *, what: str = "config") -> dict[str, Any]:
    """A TOML path, or the name of a built-in config; a file that is not readable UTF-8 TOML
    is a ConfigError naming it."""
    return copy.deepcopy(_parsed_source(source, _source_text(source, what), what))


def _parsed_source(source: str | Path, text: str, what: str) -> dict[str, Any]:
    """The parsed TOML ``text`` of ``source`` (shared: not to be changed)."""
    try:
        return _parsed(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{what} {str(source)!r} is not valid TOML: {e}") from None


def _source_text(source: str | Path, what: str) -> str:
    path = Path(source)
    if path.is_file():
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            raise ConfigError(f"{what} {str(source)!r} is not a text (UTF-8 TOML) file") from None
        except OSError as e:
            raise ConfigError(f"{what} {str(source)!r} cannot be read: {e.strerror}") from None
    elif path.is_dir():
        raise ConfigError(f"{what} {str(source)!r} is a directory; give a TOML file or a built-in name")
    elif what == "config" and str(source) in _builtin_names():
        text = _builtin_text(str(source))
    else:
        raise ConfigError(f"{what} {str(source)!r} is neither a file nor a built-in {what} ({', '.join(builtin_names())})")
    return text


@functools.lru_cache(maxsize=32)
def _parsed(text: str) -> dict[str, Any]:
    """The TOML ``text`` parsed, kept for the next run of a study that reads the same file
    (parsing was a quarter of a short run's cost); callers get a copy."""
    return tomllib.loads(text)


MODEL_KEYS = ("model", "nominal_model")


def _resolve_model_paths(data: dict[str, Any], base: Path) -> None:
    """Model paths written in a config file are relative to that file; store them absolute so
    the saved copy of the config (config.toml of a run) still finds them."""
    reference = data.get("reference")
    if isinstance(reference, dict) and isinstance(reference.get("path"), str) and reference["path"] \
            and not Path(reference["path"]).is_absolute():  # a trajectory file, likewise
        reference["path"] = str((base / reference["path"]).resolve())
    plant = data.get("plant")
    if not isinstance(plant, dict):
        return
    for key in MODEL_KEYS:
        value = plant.get(key)
        if isinstance(value, str) and value and not Path(value).is_absolute():
            plant[key] = str((base / value).resolve())


def load_config(source: str | Path, overrides: dict[str, Any] | None = None) -> Config:
    """A validated Config from a TOML path or built-in name, with ``--set``-style overrides
    (model paths in overrides are relative to the working directory). The file is parsed and
    validated once per process and text; the overrides are applied to that validated base
    (`_overlay`), so the runs of a study validate only the tables they change."""
    text = _source_text(source, "config")
    folder = str(Path(source).resolve().parent) if Path(source).is_file() else None
    data, base = _base(source, text, folder)
    if base is None:  # the file alone is not a valid config: the overrides may make it one
        data = copy.deepcopy(data)
        for key, value in (overrides or {}).items():
            _set_dotted(data, key, value)
        return _announced(_validated(data))
    return _announced(_overlay(base, lambda name: data.get(name, _ABSENT), overrides or {}))


@functools.lru_cache(maxsize=16)
def _base(source: str | Path, text: str, folder: str | None) -> tuple[dict[str, Any], Config | None]:
    """A config file's tables (model paths made absolute; shared, not to be changed) and the
    Config they validate to (None when they do not on their own)."""
    data = copy.deepcopy(_parsed_source(source, text, "config"))
    if folder is not None:
        _resolve_model_paths(data, Path(folder))
    try:
        return data, _validated(copy.deepcopy(data))
    except ConfigError:
        return data, None
