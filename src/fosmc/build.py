"""From a Config to the objects of one run (``build_scenario``), and the run itself (``run``)."""

from __future__ import annotations

import functools
import threading
import warnings
from collections import OrderedDict
from typing import Any, Callable

import numpy as np

from .config import NOMINAL_FRICTION_KEYS, SHARED_CONTROLLER_KEYS, Config, plain
from .controllers import registry
from .controllers.keys import ControllerKeys
from .disturbances import make_disturbance
from .errors import ConfigError, ConfigWarning
from .models import TwoLinkArm
from .models.uncertainty import Friction, Uncertainty
from .plants import make_plant
from .references import make_reference
from .result import Result
from .scenario import ActuatorSpec, RunSpec, Scenario, SensorSpec


def uncertainty(cfg: Config) -> Uncertainty:
    u = cfg.uncertainty
    vec = lambda x: tuple(float(v) for v in np.atleast_1d(x))  # noqa: E731
    return Uncertainty(
        cfg.seed if u.seed is None else u.seed, u.mass, u.inertia, u.com, vec(u.mass_scale), vec(u.inertia_scale),
        u.payload_mass, tuple(u.payload_com), tuple(u.payload_inertia), vec(u.viscous), vec(u.coulomb),
        vec(u.coulomb_smoothing),
    )


def model_backend(path: str) -> str:
    """Which library reads a model file: Pinocchio for a .urdf, MuJoCo for anything else (MJCF)."""
    return "pinocchio" if str(path).lower().endswith(".urdf") else "mujoco"


def load_model(path: str, kind: str | None = None, *, gravity=None, contacts: bool = False, dynamics: str = "compiled",
               locked: dict[str, float] | None = None):
    """A URDF (Pinocchio) or MJCF (MuJoCo) model; ``kind`` 'pinocchio'/'mujoco', or by extension;
    ``dynamics``: "compiled" (fosmc's compiled tree) or "engine" (the library from Python);
    ``locked``: joints frozen at a position (joint name -> rad or m)."""
    if (kind or model_backend(path)) == "pinocchio":
        from .models.pinocchio_model import PinocchioModel

        return PinocchioModel.from_urdf(path, gravity=gravity, dynamics=dynamics, locked=locked)
    from .models.mujoco_model import MujocoModel

    return MujocoModel.from_mjcf(path, gravity=gravity, contacts=contacts, dynamics=dynamics, locked=locked)


def build_models(cfg: Config) -> tuple[Any, Any, Any]:
    """(true model, plant, nominal model) of a config; the true model is the plant's base model
    changed by ``[uncertainty]``, the nominal one is what the controller is built on."""
    p, u = cfg.plant, uncertainty(cfg)
    if p.kind == "two_link":
        base = TwoLinkArm(tuple(p.masses), p.l1, p.r1, p.r2, p.J1, p.J2, p.g, p.m11)
        true_model = base.perturbed(u)
        return true_model, make_plant(true_model), _with_nominal_friction(
            cfg, base.with_masses(tuple(cfg.controller.nominal_masses)))
    load = functools.partial(load_model, gravity=p.gravity, contacts=p.contacts, dynamics=p.dynamics,
                             locked=p.locked_joints)
    true_model = _with_file_friction(cfg, load(p.model, p.kind)).perturbed(u)
    nominal = _with_file_friction(cfg, load(p.nominal_model) if p.nominal_model else load(p.model, p.kind))
    if nominal.n != true_model.n:
        raise ConfigError(f"plant.nominal_model has {nominal.n} joints, plant.model has {true_model.n}")
    nominal = _with_nominal_friction(cfg, nominal)
    if p.kind == "mujoco":
        from .plants.mujoco_plant import MujocoPlant

        return true_model, MujocoPlant(true_model, cfg.sim.dt), nominal
    return true_model, make_plant(true_model), nominal  # compiled RK4 unless plant.dynamics = "engine"


def nominal_friction(cfg: Config, n: int) -> Friction | None:
    """The friction of the controller's model (``controller.nominal_viscous``, ``nominal_coulomb``,
    ``nominal_coulomb_smoothing``, each one value or one per joint), or None when all are 0."""
    c = cfg.controller
    values = [tuple(float(v) for v in np.atleast_1d(getattr(c, key))) for key in NOMINAL_FRICTION_KEYS]
    if not any(any(v) for v in values):
        return None
    per_joint = []
    for key, v in zip(NOMINAL_FRICTION_KEYS, values):
        if len(v) not in (1, n):
            raise ConfigError(f"controller.{key} = {list(v)} is out of range: must be one value or {n} (one per joint)")
        per_joint.append(v * n if len(v) == 1 else v)
    return Friction(*per_joint)


def _with_nominal_friction(cfg: Config, nominal):
    """The nominal model with the controller's friction added (unchanged when there is none)."""
    friction = nominal_friction(cfg, nominal.n)
    if friction is None:
        return nominal
    with_friction = getattr(nominal, "with_friction", None)
    if with_friction is None:
        raise ConfigError(f"controller.nominal_coulomb / nominal_viscous: the nominal model "
                          f"({type(nominal).__name__}) has no friction model; a two-link or URDF nominal has")
    return with_friction(nominal.friction.plus(friction))


def _with_file_friction(cfg: Config, model):
    """A URDF model with its file's joint friction (``plant.model_friction``), else as loaded."""
    if not cfg.plant.model_friction:
        return model
    reader = getattr(model, "file_friction", None)
    if reader is None:
        raise ConfigError(f"plant.model_friction = true reads a URDF's <dynamics damping friction>; "
                          f"{getattr(model, 'source', '') or type(model).__name__} is not a URDF model (an MJCF "
                          "plant already applies its own damping and frictionloss)")
    return model.with_friction(reader())


def build_controller(cfg: Config, nominal, spec: RunSpec | None = None) -> Any:
    """The controller of ``cfg.controller.kind`` on ``nominal``, from the keys its law reads
    (``spec``: the run's settings, default ``run_spec(cfg)``; its period and torque box).

    Controllers are immutable, and the runs of a study or a batch mostly differ in the plant, so
    the last few are kept by value (law, table, the nominal model's parameters, period, horizon,
    box): a run built from equal inputs gets the same controller, with its layout and operator
    designs already made (building one was a fifth of a short run)."""
    law = registry.get(cfg.controller.kind)
    table = {k: v for k, v in cfg.controller.model_dump().items() if k not in SHARED_CONTROLLER_KEYS}
    spec = run_spec(cfg) if spec is None else spec
    box = (spec.actuator.torque_limit, cfg.actuator.rate_limit) if getattr(law, "reads_actuator", False) else None
    key = _controller_key(law, table, nominal, spec.control_dt, cfg.sim.t_final, box)
    if key is not None:
        with _CONTROLLERS_LOCK:
            if (hit := _CONTROLLERS.get(key)) is not None:
                _CONTROLLERS.move_to_end(key)
                return hit
    kwargs = law.from_config(ControllerKeys(table))
    if box is not None:  # a law that projects onto the actuator's box itself
        kwargs.update(torque_limit=box[0], rate_limit=box[1])
    controller = law(nominal, **kwargs, control_dt=spec.control_dt, horizon=cfg.sim.t_final)
    if key is not None:
        with _CONTROLLERS_LOCK:
            _CONTROLLERS[key] = controller
            while len(_CONTROLLERS) > KEPT_CONTROLLERS:
                _CONTROLLERS.popitem(last=False)
    return controller


KEPT_CONTROLLERS = 16
_CONTROLLERS: OrderedDict[tuple, Any] = OrderedDict()  # the last controllers built, by value
_CONTROLLERS_LOCK = threading.Lock()


def _controller_key(law: type, table: dict[str, Any], nominal, control_dt: float, horizon: float, box) -> tuple | None:
    """What a controller is built from, as exact values (reprs of plain values, the nominal
    model's packed parameters as bytes), or None when some part has no such form (a URDF or
    MJCF nominal model: built each time)."""
    packed = getattr(nominal, "packed", None)
    if not isinstance(packed, np.ndarray) or not all(plain(v) for v in table.values()) or not plain(box):
        return None
    return (law, type(nominal), packed.tobytes(), repr(table), repr((control_dt, horizon, box)))


def model_torque_limits(cfg: Config, true_model) -> tuple[float, ...]:
    """``actuator.torque_limit = "model"``: the per-joint limits the plant's model file gives."""
    reader = getattr(true_model, "torque_limits", None)
    if true_model is None or reader is None:
        raise ConfigError("actuator.torque_limit = 'model' reads the limits of a URDF or MJCF model "
                          f"(plant.kind = {cfg.plant.kind!r} has none): give the limit in N m")
    limits = np.asarray(reader(), dtype=float)
    missing = [name for name, v in zip(getattr(true_model, "joint_names", range(len(limits))), limits)
               if not (np.isfinite(v) and v > 0)]
    if missing:
        raise ConfigError(f"actuator.torque_limit = 'model': {getattr(true_model, 'source', '') or 'the model'} gives no "
                          f"torque limit for joint(s) {missing} (URDF <limit effort>, MJCF ctrlrange/forcerange/"
                          "actuatorfrcrange): give the limits in N m")
    return tuple(float(v) for v in limits)


def run_spec(cfg: Config, true_model=None) -> RunSpec:
    """The run's settings; ``true_model`` resolves ``actuator.torque_limit = "model"``."""
    s, sensor = cfg.sim, cfg.sensor
    box = cfg.actuator.torque_limit
    if box == "model":
        box = model_torque_limits(cfg, true_model)
    noise_q, noise_dq = cfg.noise()
    return RunSpec(plant_dt=s.dt, t_final=s.t_final, q0=tuple(cfg.initial.q0), dq0=tuple(cfg.initial.dq0),
                   max_abs_state=s.max_abs_state, max_abs_torque=s.max_abs_torque,
                   disturbance_hold=cfg.disturbance.hold, log_every=s.log_every, control_dt=s.control_dt,
                   actuator=ActuatorSpec(torque_limit=None if box is None else tuple(np.atleast_1d(box)),
                                         rate_limit=cfg.actuator.rate_limit, lag=cfg.actuator.lag),
                   faults=faults_of(cfg, true_model), detection=cfg.detection.spec(), frame=cfg.metrics.frame,
                   sensor=SensorSpec(delay=sensor.delay, q_resolution=sensor.q_resolution,
                                     velocity=sensor.velocity_signal, noise_q=noise_q, noise_dq=noise_dq,
                                     noise_seed=cfg.seed if s.noise_seed is None else s.noise_seed),
                   estimator=cfg.estimator_spec())


def faults_of(cfg: Config, model=None) -> tuple:
    """The config's ``[[fault]]`` tables as FaultSpecs, each joint resolved by name or 1-based
    position against ``model``'s joints (default: the two-link arm's)."""
    from .faults import FaultSpec, joint_index

    n = len(cfg.initial.q0) if model is None else model.n
    names = tuple(getattr(model, "joint_names", ())) or tuple(f"joint{i + 1}" for i in range(n))
    out = []
    for i, f in enumerate(cfg.fault):
        where = f"fault[{i}]"
        out.append(FaultSpec(kind=f.kind, joint=joint_index(f.joint, names, n, where), time=f.time, factor=f.factor,
                             value=f.value, where=where))
    return tuple(out)


def reference_of(cfg: Config, n: int | None = None, model=None):
    """The reference of ``cfg`` (``n`` joints; default: the number of initial angles). Waypoints
    without times and without ``reference.max_velocity`` are timed by ``model``'s velocity limits
    (the URDF's), where it has them."""
    r = cfg.reference
    params = r.model_dump(exclude={"kind"})
    if r.kind == "waypoints" and r.times is None and r.max_velocity is None and model is not None:
        limits = getattr(model, "velocity_limits", None)
        if limits is not None:
            v = np.asarray(limits(), dtype=float)
            params["max_velocity"] = np.where(np.isfinite(v) & (v > 0), v, np.inf).tolist()
    return make_reference(r.kind, len(cfg.initial.q0) if n is None else n, **params)


def reference_warnings(reference, model, spec: RunSpec) -> list[str]:
    """Where the reference leaves the model's position or velocity limits (the URDF's/MJCF's), on
    the control grid: one message per joint, naming the first time, the waypoint or file sample
    nearest to it, and the limit."""
    from .references import sample

    lower_upper = getattr(model, "position_limits", None)
    velocity = getattr(model, "velocity_limits", None)
    if lower_upper is None and velocity is None or not hasattr(reference, "packed"):
        return []
    n = model.n
    lo, hi = lower_upper() if lower_upper is not None else (np.full(n, -np.inf), np.full(n, np.inf))
    vmax = np.asarray(velocity(), dtype=float) if velocity is not None else np.full(n, np.inf)
    samples = int(round(spec.t_final / spec.control_dt)) + 1  # the control grid, at most 100,001 points of it
    t = np.linspace(0.0, spec.t_final, min(samples, 100_001))
    qd, dqd, _ = sample(reference, t)
    names = getattr(model, "joint_names", tuple(f"joint{i + 1}" for i in range(n)))
    out = []
    for i in range(n):
        for what, bad, value, limit in (
                ("position limits", (qd[:, i] < lo[i] - 1e-9) | (qd[:, i] > hi[i] + 1e-9), qd[:, i],
                 f"[{lo[i]:.4g}, {hi[i]:.4g}]"),
                ("velocity limit", np.abs(dqd[:, i]) > vmax[i] * (1 + 1e-9) if vmax[i] > 0 else np.zeros(t.size, bool),
                 dqd[:, i], f"{vmax[i]:.4g}")):
            k = np.flatnonzero(bad)
            if k.size:
                out.append(f"reference: joint {names[i]!r} leaves its {what} {limit} at t = {t[k[0]]:.4g} s "
                           f"(value {value[k[0]]:.4g}; {_nearest_point(reference, t[k[0]])}), "
                           f"in {k.size} of {t.size} samples")
    return out


def _nearest_point(reference, t: float) -> str:
    marks = getattr(reference, "marks", None)
    if marks is not None:
        j = int(np.argmin(np.abs(marks[0] - t)))
        return f"nearest waypoint: row {j} of reference.positions, t = {marks[0][j]:.4g} s"
    breaks = getattr(reference, "breaks", None)
    if breaks is not None:
        j = int(np.argmin(np.abs(breaks - t)))
        return f"nearest sample of the file: row {j + 1} after the header, t = {breaks[j]:.4g} s"
    return "reference.kind's formula"


def build_scenario(cfg: Config) -> Scenario:
    """Plant, controller, reference, disturbance and run settings of ``cfg``, checked before the
    first step ([`check_physics`][fosmc.build.check_physics])."""
    true_model, plant, nominal = build_models(cfg)
    spec = run_spec(cfg, true_model)
    check_physics(cfg, true_model, nominal, spec)
    controller = build_controller(cfg, nominal, spec)
    n = nominal.n
    d = cfg.disturbance
    disturbance = make_disturbance(d.kind, n, **d.model_dump(exclude={"kind", "hold"}))
    if hasattr(plant, "check_torque_box"):  # a plant that would clamp the torque itself (MuJoCo)
        plant.check_torque_box(spec.actuator.limits(n))
    check_faults(spec, plant)
    if spec.frame is not None:
        from .task import check_frame

        check_frame(true_model, spec.frame, np.array([cfg.initial.q0], float))
    reference = reference_of(cfg, n, nominal)
    notes = reference_warnings(reference, nominal, spec)
    for note in notes:
        warnings.warn(note, ConfigWarning, stacklevel=2)
    return Scenario(plant, controller, reference, disturbance, spec, cfg, notes=tuple(notes))


def check_faults(spec: RunSpec, plant) -> None:
    """A lock needs a plant that can hold a joint: fosmc's own integrators (compiled, or numpy
    RK4 on a Pinocchio model) can; MuJoCo's cannot be told to here."""
    from .models.base import compiled_form_of

    if compiled_form_of(plant) is not None or hasattr(plant, "lock"):
        return
    for f in spec.faults:
        if f.kind == "lock":
            raise ConfigError(f"{f.where}.kind = 'lock': a {type(plant).__name__} cannot hold a joint mid-run (MuJoCo "
                              "integrates the plant itself); use a URDF plant (plant.kind = 'pinocchio'), or "
                              "effectiveness and bias faults, which every plant takes")


def check_config(cfg: Config) -> Scenario:
    """Every check a run makes before its first step, without running it (``fosmc config show``):
    the scenario's ([`check_physics`][fosmc.build.check_physics]) and the memory check of
    [`fosmc.simulate.simulate`][fosmc.simulate.simulate]."""
    from .simulate import check_memory, compiled_unavailable

    sc = build_scenario(cfg)
    check_memory(sc.spec, sc.controller.n, thinned=sc.spec.log_every > 1 and compiled_unavailable(sc) is None)
    return sc


def check_physics(cfg: Config, true_model, nominal, spec: RunSpec) -> None:
    """The initial state has one value per joint and lies inside the bounds; the true and the
    nominal M(q0) are positive definite (else the links without mass or inertia are named); a
    q0 outside the model file's joint limits is a warning."""
    n = nominal.n
    for key, v in (("initial.q0", cfg.initial.q0), ("initial.dq0", cfg.initial.dq0)):
        if len(v) != n:
            raise ConfigError(f"{key} = {list(v)!r}: the model has {n} joints, so {key} needs {n} values")
        big = [i for i, x in enumerate(v) if abs(x) > cfg.sim.max_abs_state]
        if big:
            raise ConfigError(f"{key}[{big[0]}] = {v[big[0]]!r} exceeds sim.max_abs_state = {cfg.sim.max_abs_state:g} "
                              "(the run would stop as diverged at its first sample)")
    spec.actuator.limits(n)  # one torque limit, or one per joint
    q0, dq0 = np.array(cfg.initial.q0, float), np.array(cfg.initial.dq0, float)
    for role, model, key in (("plant", true_model, "plant.model"), ("nominal", nominal, "plant.nominal_model")):
        M, b = np.empty((n, n)), np.empty(n)
        model.mass_and_bias(q0, dq0, M, b)
        source = getattr(model, "source", "") or ""
        where = f"{key} = {source!r}" if source else ("plant.masses" if role == "plant" else "controller.nominal_masses")
        if not (np.all(np.isfinite(M)) and np.all(np.isfinite(b))):
            raise ConfigError(f"{where}: the {role} model's M(q0) or C(q0, dq0) dq0 + G(q0) is not finite at "
                              f"initial.q0 = {list(cfg.initial.q0)}")
        lam = np.linalg.eigvalsh(0.5 * (M + M.T))
        if not lam[0] > 1e-12 * max(abs(lam[-1]), 1.0):
            links = getattr(model, "links", None)
            names = getattr(model, "joint_names", ())
            empty = []
            if links is not None:
                for i, link in enumerate(links()):
                    if link.mass <= 0 or not np.any(np.asarray(link.inertia) != 0):
                        empty.append(f"the link moved by joint {names[i] if i < len(names) else i + 1!r} "
                                     f"(mass {link.mass:g}, inertia {'zero' if not np.any(link.inertia) else 'set'})")
            detail = ("; " + ", ".join(empty)) if empty else ""
            raise ConfigError(f"{where}: the {role} mass matrix M(q0) is not positive definite (smallest eigenvalue "
                              f"{lam[0]:.3g}){detail}: every moving link needs a mass and a rotational inertia")
    limits = getattr(true_model, "position_limits", None)
    if limits is not None:
        lo, hi = limits()
        names = getattr(true_model, "joint_names", ())
        out = [i for i in range(n) if not lo[i] <= q0[i] <= hi[i]]
        if out:
            listed = ", ".join(f"initial.q0[{i}] = {q0[i]:g} (joint {names[i]!r}: [{lo[i]:g}, {hi[i]:g}])" for i in out)
            warnings.warn(f"outside the model's joint limits: {listed}", ConfigWarning, stacklevel=3)


def run(cfg: Config, *, engine: str = "auto", progress: Callable[[float], None] | None = None) -> Result:
    """Simulate one config. Raises DivergenceError (with the partial result) if it diverges."""
    from .simulate import simulate

    return simulate(build_scenario(cfg), engine=engine, progress=progress)
