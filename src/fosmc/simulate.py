"""The one fixed-step sampled-data loop: ``simulate(scenario, *, engine, progress) -> Result``.

At every sample t_k = k control_dt the controller reads (q_k, dq_k) (plus measurement noise, if
any) and the reference, computes tau_k, and the plant advances over [t_k, t_k + control_dt] in
steps of plant_dt by RK4 with tau_k
held (zero-order hold) and tau_d at the RK4 stage times (or held, see ``disturbance_hold``).
The controller also runs at the last sample so that every signal has K = N + 1 samples.

Engines (the per-sample steps are shared, [`fosmc.engines.step`][fosmc.engines.step]):

* ``compiled``: the whole loop in one compiled function ([`fosmc.engines.compiled`][fosmc.engines.compiled]), when
  the plant and the controller's nominal model both declare a compiled form;
* ``python``: the same steps called once per sample from Python around a Python plant or
  nominal model ([`fosmc.engines.python`][fosmc.engines.python]);
* ``auto`` (default): ``compiled`` where possible. Both give the same numbers.
"""

from __future__ import annotations

import math
import os
import platform
import sys
import threading
import warnings
from collections import OrderedDict
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .controllers.layout import io_size
from .engines.bundles import Chain, Inputs, LawArrays, LoopParam, LoopSettings, Logs, Models, Scratch, scratch
from .errors import ConfigError, DivergenceError, OptionError, ShapeError, StepSizeWarning
from .models.base import TWO_LINK, compiled_form_of
from .references import PRECOMPUTED
from .references import sample as sample_reference
from .result import MetricSignals, Result, RunInfo, thin_index
from .scenario import Scenario

ENGINES = ("auto", "compiled", "python")


@dataclass(eq=False)
class LoopArrays:
    """Every array one run reads and writes (time-major), and the law's state S and io X."""

    t: np.ndarray
    ref_kind: int  # the reference's compiled kind, or PRECOMPUTED (then qd, dqd, ddqd are its samples)
    rp: np.ndarray  # the compiled reference's parameters
    qd: np.ndarray
    dqd: np.ndarray
    ddqd: np.ndarray  # (0, n) for a compiled reference: the loop evaluates it at each sample
    e1: np.ndarray
    td_all: np.ndarray  # (2 m N + 1, n): tau_d at every plant step's start and middle (m steps per sample)
    noise_q: np.ndarray  # (N + 1, n), or (0, n) without noise
    noise_dq: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    tau_cmd: np.ndarray
    tau_del: np.ndarray  # the delivered torque (tau itself without faults or a lag)
    s: np.ndarray
    e2: np.ndarray
    xi: np.ndarray
    S: np.ndarray
    X: np.ndarray
    limit: np.ndarray  # the torque box per joint (inf: none)
    lp: np.ndarray  # the sensor's and actuator's settings (RunSpec.loop_params)
    ls: np.ndarray  # their state, advanced by the loop (RunSpec.loop_state)
    q_hat: np.ndarray  # what the law read (the estimator's output); (0, n) without an estimator
    dq_hat: np.ndarray
    act: np.ndarray  # the actuator's state (fosmc.engines.bundles.ACTUATOR)
    faults: np.ndarray  # (F, 4) fosmc.faults.fault_table


def compiled_unavailable(sc: Scenario) -> str | None:
    """Why ``sc`` cannot run in the compiled engine (None when it can)."""
    if compiled_form_of(sc.plant) is None:
        return f"the plant ({type(sc.plant).__name__}) is stepped from Python"
    if compiled_form_of(sc.controller.nominal) is None:
        return f"the nominal model ({type(sc.controller.nominal).__name__}) is evaluated from Python"
    return None


def resolve_hold(requested: str, plant) -> str:
    holds = tuple(getattr(plant, "disturbance_holds", ("stage", "step")))
    if requested == "auto":
        return holds[0]
    if requested not in holds:
        raise OptionError("disturbance.hold", requested, f"one of {('auto', *holds)}",
                          reason=f"is not possible with {type(plant).__name__}: it holds the disturbance over each "
                                 f"step (use {' or '.join(repr(h) for h in ('auto', *holds))})")
    return requested


def versions() -> dict[str, str]:
    """Versions of Python, fosmc, numpy, scipy, numba, and of Pinocchio/MuJoCo when loaded."""
    import numba
    import scipy

    from . import __version__

    out = {"fosmc": __version__, "numpy": np.__version__, "scipy": scipy.__version__, "numba": numba.__version__,
           "python": platform.python_version()}
    for name in ("pinocchio", "mujoco"):
        if (mod := sys.modules.get(name)) is not None:
            out[name] = getattr(mod, "__version__", "?")
    return out


def simulate(scenario: Scenario, *, engine: str = "auto", progress: Callable[[float], None] | None = None) -> Result:
    """Run one closed loop and return its [`Result`][fosmc.result.Result].

    Raises [`DivergenceError`][fosmc.errors.DivergenceError] (with ``.result`` holding everything computed
    so far) when q, dq, tau or s becomes non-finite, or |q|, |dq| exceed
    ``scenario.spec.max_abs_state`` or |tau| exceeds ``max_abs_torque``. Warns
    ([`StepSizeWarning`][fosmc.errors.StepSizeWarning]) when the step is in the region where the
    controller's sampled loop is known to ring or diverge. ``progress`` is called with the
    completed fraction about every 2 % of the run. ``engine``: see the module docstring.
    """
    sc, spec = scenario, scenario.spec
    if engine not in ENGINES:
        raise OptionError("engine", engine, f"one of {ENGINES}")
    ctrl = sc.controller
    hold = resolve_hold(spec.disturbance_hold, sc.plant)
    reason = compiled_unavailable(sc)
    use_compiled = reason is None if engine == "auto" else engine == "compiled"
    if use_compiled and reason is not None:
        raise OptionError("engine", engine, "one of ('auto', 'python') for this scenario",
                          reason=f"is not possible here: {reason} (the compiled engine needs a plant and a nominal "
                                 "model with a compiled form; use 'auto' or 'python')")
    n, control_dt, N = ctrl.n, spec.control_dt, spec.steps
    q0, dq0 = np.asarray(spec.q0, dtype=float), np.asarray(spec.dq0, dtype=float)
    for name, v in (("initial.q0", q0), ("initial.dq0", dq0)):
        if v.shape != (n,):
            raise ShapeError(f"{name} must have shape ({n},), got {v.shape}")
        if not np.all(np.isfinite(v)):
            raise OptionError(name, v.tolist(), "finite numbers")
    thinned = spec.log_every > 1 and use_compiled
    check_memory(spec, n, thinned=thinned)
    notes = []
    if message := ctrl.step_size_check(control_dt):
        warnings.warn(message, StepSizeWarning, stacklevel=2)
        notes.append(message)
    notes = [*sc.notes, *notes]
    if sc.config is not None:
        notes = [*sc.config.warnings, *notes]

    hold_code = ("stage", "step").index(hold)
    cfg = sc.config
    info = RunInfo(
        status="ok", label=ctrl.label, engine="compiled" if use_compiled else "python",
        plant_dt=spec.plant_dt, control_dt=control_dt, t_final=N * control_dt, torque_limit=None if spec.actuator.torque_limit is None else tuple(spec.actuator.limits(n)),
        n_joints=n, disturbance_hold=hold, noise_q=spec.sensor.noise_q, noise_dq=spec.sensor.noise_dq,
        seed=None if cfg is None else cfg.seed, t1_bound=ctrl.t1_bound(),
        joint_names=_joint_names(sc), faults=tuple(f.describe(_joint_names(sc)) for f in spec.faults),
        config=None if cfg is None else cfg.to_dict(), versions=versions(), warnings=tuple(notes),
        reference_marks=_marks(sc.reference),
    )
    if thinned:
        return _run_thinned(sc, N, n, q0, dq0, hold_code, progress, info)
    a = _arrays(sc, N, n, q0, dq0)
    status = np.zeros(4, dtype=np.int64)
    if use_compiled:
        _run_compiled(sc, a, hold_code, status, progress)
    else:
        from .engines import python as python_engine

        if progress is not None:
            progress(0.0)
        python_engine.run(sc, a, hold_code, status, progress)
    if progress is not None and not status[0]:
        progress(1.0)
    if status[0]:
        _hold_at_state_stop(status, int(status[1]), [a.tau, a.tau_cmd, a.tau_del, a.s, a.e2, a.xi, a.q_hat,
                                                     a.dq_hat])
        err = _divergence(a, info, status, spec)
        if spec.log_every > 1:
            err.result = err.result.thinned(spec.log_every)
        raise err
    result = _result(a, N + 1, info, spec.control_every)
    if spec.detection is not None:
        result = _detected(result, sc)
    if spec.frame is not None:
        from .task import with_frame

        result = with_frame(result, sc.true_model, spec.frame)
    # the Python-driven engine logs every sample and thins afterwards (same numbers, full memory)
    return result.thinned(spec.log_every) if spec.log_every > 1 else result


MEMORY_FRACTION = 0.8  # of the memory available when the run starts
# a run that needs less than this is not checked against the free memory (reading it was a
# twentieth of a short study run; a machine without 16 MB to spare fails anyway)
SMALL_RUN_BYTES = 16 * 2**20


def memory_estimate(spec, n: int, *, thinned: bool = False) -> int:
    """Bytes one run allocates: the logs (every sample, or every log_every-th plus the metric
    signals at every sample), the disturbance samples, the noise, and the metrics' temporaries."""
    K = spec.steps + 1
    logged = 8 * (1 + 9 * n + 3)  # t, q, dq, qd, dqd, e1, tau, tau_cmd, s, e2 (n each), xi (3)
    metric = 8 * (1 + 3 * n + 3)  # t, e1, tau, tau_cmd, xi
    per_sample = (metric + logged / spec.log_every) if thinned else logged
    per_sample += 2 * n * 8 * spec.control_every  # tau_d at every plant step's start and middle
    per_sample += 2 * n * 8 if spec.sensor.noisy else 0
    per_sample += 2 * n * 8  # temporaries of the summary (e^2, |diff tau|)
    return int(K * per_sample)


def available_memory() -> int | None:
    """MemAvailable of /proc/meminfo (Linux), else the physical memory, in bytes (None: unknown)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(spec, n: int, *, thinned: bool | None = None) -> None:
    """Refuse a run whose arrays will not fit in memory, before allocating anything."""
    if thinned is None:
        thinned = spec.log_every > 1
    need = memory_estimate(spec, n, thinned=thinned)
    if need <= SMALL_RUN_BYTES:
        return
    have = available_memory()
    if have is None or need <= MEMORY_FRACTION * have:
        return
    gib = 2**30
    raise ConfigError(
        f"sim.t_final = {spec.t_final:g} s at a control period of {spec.control_dt:g} s is {spec.steps:,} steps: the run "
        f"needs about "
        f"{need / gib:.3g} GiB, and {have / gib:.3g} GiB is available. Shorten sim.t_final, raise sim.dt, or keep "
        f"every K-th sample with sim.log_every = K (fosmc run --log-every K); the metrics still use every sample, "
        f"so about {memory_estimate(spec, n, thinned=True) / gib:.3g} GiB is the least this run can take at "
        f"log_every = {max(spec.log_every, 1)}")


CHUNK = 1 << 15  # samples per call of the compiled loop when the logs are thinned


def _run_thinned(sc: Scenario, N: int, n: int, q0, dq0, hold: int, progress, info: RunInfo) -> Result:
    """The compiled loop over chunks of CHUNK samples, keeping every log_every-th sample of the
    logs and the metric signals (t, e1, tau, tau_cmd, xi) of every sample. The numbers are those
    of a full-resolution run: the chunks continue one another's state exactly."""
    from .engines.compiled import loop_call

    ctrl, spec = sc.controller, sc.spec
    h, m, K = spec.control_dt, spec.control_every, N + 1
    keep = thin_index(K, spec.log_every)
    t = np.arange(K) * h
    e1, tau, xi = np.empty((K, n)), np.empty((K, n)), np.empty((K, 3))
    tau_cmd = np.empty((K, n)) if spec.actuator.acts else tau
    hat = ("q_hat", "dq_hat") if read_logged(spec) else ()
    delivered = ("tau_del",) if spec.actuated else ()
    logs = {name: np.empty((keep.size, n)) for name in ("q", "dq", "qd", "dqd", "s", "e2", *hat, *delivered)}
    inp = _inputs(sc, N, n, t)
    ref, td_all, noise_q, noise_dq = inp.ref, inp.td_all, inp.noise_q, inp.noise_dq
    rows = min(CHUNK, N) + 1
    buf = {name: np.empty((rows, n)) for name in logs}
    buf["q"][0], buf["dq"][0] = q0, dq0
    chain = Chain(spec.actuator.limits(n), spec.loop_params(), spec.loop_state(n), spec.actuator_state(n),
                  spec.fault_table(n))
    if spec.faults:
        _stop_locked_at_start(sc, buf["q"][0], buf["dq"][0], chain.act)
    settings, models, work = _loop_bundles(sc, hold, inp.ref_kind, noise_q.shape[0] > 0, chain.lp)
    law = LawArrays(ctrl.P, ctrl.L, ctrl.init_state().S, np.zeros(io_size(n)))
    status = np.zeros(4, dtype=np.int64)
    empty = np.empty((0, n))
    k0 = 0
    if progress is not None:
        progress(0.0)
    while True:
        k1 = min(k0 + CHUNK, N)
        r, last = k1 - k0 + 1, k1 == N
        v = {name: b[:r] for name, b in buf.items()}
        if ref is None:
            qd, dqd, ddqd = v["qd"], v["dqd"], np.empty((0, n))
        else:
            qd, dqd, ddqd = ref[0][k0 : k1 + 1], ref[1][k0 : k1 + 1], ref[2][k0 : k1 + 1]
        nq = noise_q[k0 : k1 + 1] if noise_q.shape[0] else empty
        ndq = noise_dq[k0 : k1 + 1] if noise_dq.shape[0] else empty
        inputs = Inputs(inp.rp, td_all[2 * m * k0 : 2 * m * k1 + 1], nq, ndq)
        chunk_logs = Logs(v["q"], v["dq"], qd, dqd, ddqd, e1[k0 : k1 + 1], tau[k0 : k1 + 1], tau_cmd[k0 : k1 + 1],
                          v.get("tau_del", tau[k0 : k1 + 1]), v["s"], v["e2"], xi[k0 : k1 + 1], v.get("q_hat", empty),
                          v.get("dq_hat", empty))
        loop_call((0, r if last else r - 1, k0), settings, law, chain, models, inputs, chunk_logs, work, status)
        if status[0]:
            _hold_at_state_stop(status, int(status[1]), [chunk_logs.tau, chunk_logs.tau_cmd, chunk_logs.tau_del,
                                                         chunk_logs.s,
                                                         chunk_logs.e2, chunk_logs.xi, chunk_logs.q_hat,
                                                         chunk_logs.dq_hat])
        chunk = {**v, "qd": qd, "dqd": dqd}  # this chunk's rows of every thinned log
        end = k0 + int(status[1]) if status[0] else (k1 if last else k1 - 1)  # last sample written
        sel = keep[(keep >= k0) & (keep <= end)]
        at = np.searchsorted(keep, sel)
        for name in logs:
            logs[name][at] = chunk[name][sel - k0]
        if status[0]:
            every = {"t": t, "e1": e1, "tau": tau, "xi": xi, "tau_cmd": tau_cmd}
            raise _thinned_divergence(chunk, every, td_all, keep, logs, status, k0, info, spec)
        if last:
            break
        buf["q"][0], buf["dq"][0] = buf["q"][r - 1], buf["dq"][r - 1]
        k0 = k1
        if progress is not None:
            progress(k0 / K)
    if progress is not None:
        progress(1.0)
    return _assemble(keep, {"t": t, "e1": e1, "tau": tau, "xi": xi, "tau_cmd": tau_cmd}, logs, td_all[2 * m * keep],
                     info, full=MetricSignals(t, e1, tau, xi, tau_cmd))


def _thinned_divergence(chunk: dict, every: dict, td_all, keep, logs: dict, status, k0: int, info: RunInfo,
                        spec) -> DivergenceError:
    """The DivergenceError of a thinned run: the kept rows up to the offending sample (always
    kept) and the metric signals (``every``: t, e1, tau, xi, tau_cmd at every sample) up to it."""
    k = int(status[1])
    g = k0 + k
    rows = keep[keep < g]
    part = {name: np.concatenate([logs[name][: rows.size], chunk[name][k : k + 1]]) for name in logs}
    idx = np.r_[rows, g]
    full = MetricSignals(*(every[name][: g + 1] for name in ("t", "e1", "tau", "xi", "tau_cmd")))
    local = {"tau": every["tau_cmd"][k0:], "s": chunk["s"], "q": chunk["q"], "dq": chunk["dq"]}
    return _diverged(status, local, every["t"][g], g, spec, info,
                     lambda inf: _assemble(idx, every, part, td_all[2 * spec.control_every * idx], inf, full=full))


_SAMPLES: OrderedDict[bytes, np.ndarray] = OrderedDict()  # the last disturbance samples, by value
_SAMPLES_LOCK = threading.Lock()
_SAMPLES_BYTES = 64 * 2**20


def disturbance_samples(disturbance, N: int, plant_dt: float) -> np.ndarray:
    """tau_d at t_k and t_k + plant_dt/2 for k = 0 .. N (plant steps), shape (2N + 1, n), read-only.

    Every run of a batch or a study on the same grid has the same disturbance, and evaluating it
    is an eighth of a paper run (600,000 sines), so the latest samples are kept by value (up to
    64 MB in all), as the operator designs are; a disturbance without ``packed()`` is evaluated
    each time."""
    key = None
    if hasattr(disturbance, "packed"):
        key = np.concatenate([disturbance.packed(), [N, plant_dt]]).tobytes()
        with _SAMPLES_LOCK:
            if (hit := _SAMPLES.get(key)) is not None:
                _SAMPLES.move_to_end(key)
                return hit
    td = np.ascontiguousarray(disturbance.evaluate(np.arange(2 * N + 1) * (plant_dt / 2)), dtype=float)
    td.setflags(write=False)
    if key is not None and td.nbytes <= _SAMPLES_BYTES:
        with _SAMPLES_LOCK:
            _SAMPLES[key] = td
            while sum(a.nbytes for a in _SAMPLES.values()) > _SAMPLES_BYTES:
                _SAMPLES.popitem(last=False)
    return td


def _marks(reference) -> dict[str, list] | None:
    marks = getattr(reference, "marks", None)
    return None if marks is None else {"t": np.asarray(marks[0]).tolist(), "q": np.asarray(marks[1]).tolist()}


def _joint_names(sc: Scenario) -> tuple[str, ...]:
    """The plant model's joint names (the nominal model's when the plant has no model)."""
    model = getattr(sc.plant, "model", sc.controller.nominal)
    return tuple(getattr(model, "joint_names", ()))


@dataclass(frozen=True, eq=False)
class LoopInputs:
    """What a run reads at every sample, whole-run long: the reference (compiled: ``kind`` and
    parameters, evaluated in the loop; else its samples ``ref``), tau_d at the start and middle of every plant step,
    and the measurement noise ((0, n) without)."""

    ref_kind: int
    rp: np.ndarray
    ref: tuple[np.ndarray, np.ndarray, np.ndarray] | None
    td_all: np.ndarray
    noise_q: np.ndarray
    noise_dq: np.ndarray


def _inputs(sc: Scenario, N: int, n: int, t: np.ndarray) -> LoopInputs:
    spec = sc.spec
    if hasattr(sc.reference, "packed"):
        ref_kind, rp = sc.reference.packed()
        rp, ref, ref_n = np.ascontiguousarray(rp, dtype=float), None, sc.reference.n
    else:
        ref_kind, rp = PRECOMPUTED, np.zeros(0)
        ref = sample_reference(sc.reference, t)
        ref_n = ref[0].shape[1]
    steps = N * spec.control_every  # the plant's integration steps
    td_all = disturbance_samples(sc.disturbance, steps, spec.plant_dt)
    if ref_n != n or td_all.shape != (2 * steps + 1, n):
        raise ShapeError(f"reference and disturbance must have {n} joints, like the controller")
    sensor = spec.sensor
    if sensor.noisy:
        rng = np.random.default_rng(sensor.noise_seed)
        std_q, std_dq = sensor.noise_std(n)  # per joint (one value: the same for all, the same bits)
        noise_q = std_q * rng.standard_normal((N + 1, n))
        noise_dq = std_dq * rng.standard_normal((N + 1, n))
    else:
        noise_q = noise_dq = np.zeros((0, n))
    return LoopInputs(int(ref_kind), rp, ref, td_all, noise_q, noise_dq)


def _arrays(sc: Scenario, N: int, n: int, q0, dq0) -> LoopArrays:
    t = np.arange(N + 1) * sc.spec.control_dt
    inp = _inputs(sc, N, n, t)
    if inp.ref is None:
        qd, dqd, ddqd = np.empty((N + 1, n)), np.empty((N + 1, n)), np.empty((0, n))
    else:
        qd, dqd, ddqd = inp.ref
    q, dq = np.empty((N + 1, n)), np.empty((N + 1, n))
    q[0], dq[0] = q0, dq0
    act = sc.spec.actuator_state(n)
    if sc.spec.faults:
        _stop_locked_at_start(sc, q[0], dq[0], act)
    # every row up to a stop is written by the loop (a result never shows the rows after it)
    empty = lambda cols: np.empty((N + 1, cols))  # noqa: E731
    tau = empty(n)
    spec = sc.spec
    tau_cmd = empty(n) if spec.actuator.acts else tau  # without a box the command is the torque
    tau_del = empty(n) if spec.actuated else tau  # without faults or a lag the torque is delivered as it is
    hat = N + 1 if read_logged(spec) else 0
    return LoopArrays(t, inp.ref_kind, inp.rp, qd, dqd, ddqd, empty(n), inp.td_all, inp.noise_q, inp.noise_dq, q, dq,
                      tau, tau_cmd, tau_del, empty(n), empty(n), empty(3), sc.controller.init_state().S,
                      np.zeros(io_size(n)), spec.actuator.limits(n), spec.loop_params(), spec.loop_state(n),
                      np.empty((hat, n)), np.empty((hat, n)), act, spec.fault_table(n))


def _stop_locked_at_start(sc: Scenario, q0: np.ndarray, dq0: np.ndarray, act: np.ndarray) -> None:
    """A joint that locks at t = 0 stops before the first sample (later locks stop at the end of
    the period before theirs, in the loop)."""
    from .engines.bundles import ACTUATOR

    n = q0.shape[0]
    starting = (ACTUATOR.view(act, "lock_at", n) == 0).astype(float)
    if not starting.any():
        return
    form = compiled_form_of(sc.plant)
    if form is None:
        sc.plant.lock(q0, dq0, starting)
        return
    from .engines.step import impact_step

    impact_step(form.code, form.handle, form.params, q0, dq0, starting, np.empty((8, n)), np.empty((n, n)))


def read_logged(spec) -> bool:
    """What the law read is logged as q_hat, dq_hat: the run has an estimator (its output) or a
    momentum observer (which reads the same)."""
    return spec.estimator.kind != "none" or spec.detection is not None


def _loop_bundles(sc: Scenario, hold: int, ref_kind: int, noisy: bool,
                  lp: np.ndarray) -> tuple[LoopSettings, Models, Scratch]:
    """The compiled loop's bundles that do not change during a run: its codes and handles, the
    models' parameters and the plant step's scratch. The loop takes its closed-form path
    (``shared``, fosmc.engines.compiled) when plant and nominal model are the two-link arm, the
    plant takes one step per period and the law reads the exact state (``lp``: the run's loop
    settings, LoopParam); otherwise it calls plant_period, compiled here on first use."""
    from .engines import step

    ctrl, spec, n = sc.controller, sc.spec, sc.controller.n
    plant, nominal = compiled_form_of(sc.plant), compiled_form_of(ctrl.nominal)
    estimate, record = step.estimator_handles(lp)
    actuated = spec.actuated
    shared = bool(plant.code == TWO_LINK and nominal.code == TWO_LINK and not noisy and spec.control_every == 1
                  and lp[LoopParam.REAL_SENSOR] == 0.0 and lp[LoopParam.ESTIMATOR] == 0.0 and not actuated)
    period = 0 if shared else (step.actuated_period_handle() if actuated else step.plant_period_handle())
    coriolis = step.coriolis_handle(nominal, True) if ctrl.uses_coriolis else step.NO_CORIOLIS
    settings = LoopSettings(hp=float(spec.plant_dt), m=int(spec.control_every), plant_code=int(plant.code),
                            nominal_code=int(nominal.code), hold=int(hold), ref_kind=int(ref_kind),
                            boxed=bool(spec.actuator.acts), actuate=step.actuate_handle() if actuated else 0,
                            shared=shared, law=ctrl.handle, plant_mass_bias=plant.handle,
                            nominal_mass_bias=nominal.handle, nominal_coriolis=coriolis, plant_period=period,
                            estimate=estimate, record=record)
    return settings, Models(plant.params, nominal.params), scratch(n)


def _run_compiled(sc: Scenario, a: LoopArrays, hold: int, status: np.ndarray, progress) -> None:
    from .engines.compiled import loop_call

    ctrl = sc.controller
    settings, models, work = _loop_bundles(sc, hold, a.ref_kind, a.noise_q.shape[0] > 0, a.lp)
    law, chain = LawArrays(ctrl.P, ctrl.L, a.S, a.X), Chain(a.limit, a.lp, a.ls, a.act, a.faults)
    inputs = Inputs(a.rp, a.td_all, a.noise_q, a.noise_dq)
    logs = Logs(a.q, a.dq, a.qd, a.dqd, a.ddqd, a.e1, a.tau, a.tau_cmd, a.tau_del, a.s, a.e2, a.xi, a.q_hat, a.dq_hat)
    K = a.q.shape[0]
    # without progress reports the loop runs in one call; with them, in chunks of 2 %
    every = K if progress is None else max((K - 1) // 50, 1)
    for k0 in range(0, K, every):
        if progress is not None:
            progress(k0 / K)
        loop_call((k0, min(k0 + every, K), 0), settings, law, chain, models, inputs, logs, work, status)
        if status[0]:
            return


def _detected(result: Result, sc: Scenario) -> Result:
    """``result`` with the momentum observer's residual over it and the first alarm of each joint
    (fosmc.detection), on the controller's model, from what the law read."""
    from dataclasses import replace

    from .detection import first_alarms, momentum_residual

    d, n = sc.spec.detection, result.q.shape[1]
    r = momentum_residual(sc.controller.nominal, result.t, result.q_hat, result.dq_hat, result.tau,
                          d.per_joint("gain", n))
    alarms = first_alarms(result.t, r, d.per_joint("threshold", n), d.persistence)
    info = replace(result.info, detection={"gain": d.gain, "threshold": d.threshold, "persistence": d.persistence,
                                           "alarm_time": alarms})
    return replace(result, residual=r, info=info)


def _assemble(rows, every_sample: dict, logged: dict, tau_d: np.ndarray, info: RunInfo,
              full: MetricSignals | None = None) -> Result:
    """The one place a Result is made from a run: ``rows`` (an index or a slice) of the signals
    logged at every sample (t, e1, tau, xi, tau_cmd: tau itself without a box), and the signals
    ``logged`` already at those rows (q, dq, qd, dqd, s, e2, and q_hat, dq_hat with an estimator,
    tau_del with faults or a lag)."""
    a, tau_cmd = every_sample, every_sample["tau_cmd"]
    return Result(t=a["t"][rows], q=logged["q"], dq=logged["dq"], qd=logged["qd"], dqd=logged["dqd"],
                  e1=a["e1"][rows], tau=a["tau"][rows], tau_d=tau_d, s=logged["s"], e2=logged["e2"], xi=a["xi"][rows],
                  info=info, full=full, tau_cmd=None if tau_cmd is a["tau"] else tau_cmd[rows],
                  q_hat=logged.get("q_hat"), dq_hat=logged.get("dq_hat"), tau_delivered=logged.get("tau_del"))


def _result(a: LoopArrays, k_end: int, info: RunInfo, m: int = 1) -> Result:
    rows = slice(0, k_end)
    names = ("q", "dq", "qd", "dqd", "s", "e2", *(("q_hat", "dq_hat") if a.q_hat.shape[0] else ()),
             *(("tau_del",) if a.tau_del is not a.tau else ()))
    return _assemble(rows, {"t": a.t, "e1": a.e1, "tau": a.tau, "xi": a.xi, "tau_cmd": a.tau_cmd},
                     {name: getattr(a, name)[rows] for name in names},
                     a.td_all[: 2 * m * (k_end - 1) + 1 : 2 * m], info)


def _diverged(status: np.ndarray, signals: dict, t_k: float, step: int, spec, info: RunInfo,
              result_of: Callable[[RunInfo], Result]) -> DivergenceError:
    """The error of a run stopped by ``status``: what crossed which bound, when (``signals``:
    tau_cmd, s, q, dq with row status[1] the offending one), and the partial result that
    ``result_of`` makes with the run's info marked diverged."""
    from dataclasses import replace

    from .engines.step import SIGNAL_NAMES

    k, code, i = int(status[1]), int(status[2]), int(status[3])
    name = SIGNAL_NAMES[code]
    value = signals[name][k, i]
    bound = {"tau": spec.max_abs_torque, "s": math.inf}.get(name, spec.max_abs_state)
    reason = "is not finite" if not math.isfinite(value) else f"= {value:.4g} exceeds the bound {bound:g}"
    msg = f"simulation diverged at t = {t_k:.6g} s (step {step}): {name}[{i}] {reason}"
    result = result_of(replace(info, status="diverged", message=msg))
    return DivergenceError(msg, time=float(t_k), signal=f"{name}[{i}]", result=result)


def _hold_at_state_stop(status: np.ndarray, k: int, signals: list[np.ndarray]) -> None:
    """A run stopped by its state at row k (q or dq beyond the bound, found after the plant's
    step) never reached the law at that sample: the controller's signals of row k (torque,
    command, s, e2, xi, the estimate) are set to those of row k - 1, which the zero-order hold
    still applies, instead of whatever the log's memory held (they were never written, so a
    diverged run's last torque, xi_final and tau_rms changed with the process's history). A stop
    by the law's own output (tau or s) leaves the offending row as the law wrote it."""
    from .engines.step import SIGNAL_NAMES

    if SIGNAL_NAMES[int(status[2])] not in ("q", "dq") or k < 1:
        return
    for x in {id(x): x for x in signals if x.shape[0] > k}.values():  # tau_cmd may be tau itself
        x[k] = x[k - 1]


def _divergence(a: LoopArrays, info: RunInfo, status: np.ndarray, spec) -> DivergenceError:
    k = int(status[1])
    return _diverged(status, {"tau": a.tau_cmd, "s": a.s, "q": a.q, "dq": a.dq}, a.t[k], k, spec, info,
                     lambda inf: _result(a, k + 1, inf, spec.control_every))
