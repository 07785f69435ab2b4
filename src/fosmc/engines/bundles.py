"""What the sampled-data loop reads and writes, named: the bundles the compiled loop takes, and
the layouts of its two small vectors (imports nothing heavy; the loops' kernels read these
names as compile-time constants).

* [`LoopParam`][fosmc.engines.bundles.LoopParam]: the actuator's, sensor's and estimator's settings vector ``lp``
  ([`loop_params`][fosmc.engines.bundles.loop_params],
  [`fosmc.scenario.RunSpec.loop_params`][fosmc.scenario.RunSpec.loop_params]);
* ``LOOP_STATE``: the loop's own state vector ``ls`` (the rate limit's last torque, the
  estimator, the delay line), carried across chunks (`loop_state`);
* ``ACTUATOR``: the vector ``act`` of a run with faults or an actuator lag (fosmc.faults): the
  torque of the period, the lag's state, the faults in effect (`actuator_state`);
* the bundles of `fosmc.engines.compiled.closed_loop`: [`LoopSettings`][fosmc.engines.bundles.LoopSettings] (scalars),
  `LawArrays`, [`Chain`][fosmc.engines.bundles.Chain] (actuator and sensor),
  [`Models`][fosmc.engines.bundles.Models], [`Inputs`][fosmc.engines.bundles.Inputs],
  [`Logs`][fosmc.engines.bundles.Logs], [`Scratch`][fosmc.engines.bundles.Scratch].
"""

from __future__ import annotations

import enum
import math
from typing import NamedTuple

import numpy as np

from ..slots import N, N2, REST, Size, Slot, VectorLayout, fixed


class LoopParam(enum.IntEnum):
    """Slots of ``lp``: the actuator's, the sensor's and the estimator's settings."""

    REAL_SENSOR = 0  # 1 when the measurement is not the exact state (delay, encoder, no velocity signal)
    DELAY = 1  # sensor.delay (control periods)
    NO_VELOCITY = 2  # 1 for sensor.velocity = "none": the sensor gives q only (dq reads 0)
    RATE = 3  # actuator.rate_limit times the control period (N m; inf: none)
    PERIOD = 4  # the control period h (s)
    MAX_STATE = 5  # a run stops when |q| or |dq| exceeds this ...
    MAX_TAU = 6  # ... or the law's |tau_cmd| this
    ESTIMATOR = 7  # the estimator's kind (fosmc.estimator.KINDS index; 0: none)
    ALPHA = 8  # difference: the velocity low-pass coefficient (1: none)
    QA = 9  # kalman, eso: accel_noise^2
    QW = 10  # eso: disturbance_noise^2
    LIPSCHITZ = 11  # levant
    PREDICT = 12  # 1: the estimate is carried over the delay with the model
    USES_MODEL = 13  # 1: the loop records the model's acceleration from the applied torque


# after the LoopParam slots, two per-joint blocks of n: joint i's encoder step (sensor.q_resolution,
# rad; 0: none) at LP_JOINTS + i, and the variance of its measured q (kalman, eso: rad^2) at
# LP_JOINTS + n + i
LP_JOINTS = len(LoopParam)


class Ids(enum.IntEnum):
    """Slots of the int64 vector of codes and handles that the per-sample steps called from
    Python (the Python-driven engine, RealTimeController) take."""

    REF_KIND = 0  # the compiled reference's kind, or PRECOMPUTED
    NOMINAL_CODE = 1  # the nominal model's compiled-model code, or PYTHON_NOMINAL
    NOMINAL = 2  # its mass_bias handle (0 for PYTHON_NOMINAL)
    LAW = 3  # the law kernel's handle
    ESTIMATE = 4  # the estimator's handles (fosmc.engines.step.estimator_handles; 0: none)
    RECORD = 5
    CORIOLIS = 6  # the nominal model's Coriolis handle for a law with uses_coriolis (NO_CORIOLIS: none)


NO_CORIOLIS = -1  # Ids.CORIOLIS of a law that does not read C0


PYTHON_NOMINAL = -1  # Ids.NOMINAL_CODE of a nominal model evaluated from Python


LOOP_STATE = VectorLayout("loop state", (
    Slot("tau_prev", N, "the torque applied at the last sample (rate limit; 0 before the first)"),
    Slot("x_hat", Size(per_joint=3), "the estimator's state: q, dq, w (n each; fosmc.estimator)", cols="n"),
    Slot("cov", Size(per_joint=9), "its covariance, per joint a 3 x 3 matrix (row-major)", cols=9),
    Slot("work_M", N2, "scratch of the model's acceleration: M0", cols="n"),
    Slot("work_r", N, "... tau - b0"),
    Slot("line", REST, "the delay line, one entry per sample: (q, dq) as measured and the model's acceleration "
                       "from the torque applied then, 3 n each, (sensor.delay + 1) entries"),
))
LS_AT = LOOP_STATE.at

ACTUATOR = VectorLayout("actuator", (
    Slot("u", N, "the period's torque after the box (tau_k)"),
    Slot("y", N, "the motor's torque at the start of the plant step (the lag's state; 0 before the first sample)"),
    Slot("gain", N, "the effectiveness in effect (1: healthy)"),
    Slot("bias", N, "the bias in effect (N m or N)"),
    Slot("locked", N, "1 for a locked joint"),
    Slot("lock_at", N, "the sample at which each joint locks (inf: never)"),
    Slot("sample", fixed(1), "the run's sample index the actuator is at (set by faults_at)"),
    Slot("decay_half", N, "exp(-h_p / 2T) of the lag over half a plant step (0: no lag)"),
    Slot("decay", N, "exp(-h_p / T) over a plant step (0: no lag)"),
    Slot("rows", Size(per_joint=3), "tau_d plus the delivered torque at the RK4 stages of one plant step", cols="n"),
))
ACT_AT = ACTUATOR.at
LINE_ENTRY = 3  # an entry of the delay line is 3 n numbers: q, dq, the acceleration


def loop_params(control_dt: float, sensor, estimator, n: int, *, rate_limit: float | None = None,
                max_abs_state: float = math.inf, max_abs_torque: float = math.inf) -> np.ndarray:
    """The vector ``lp`` (layout [`LoopParam`][fosmc.engines.bundles.LoopParam], then the
    per-joint blocks at ``LP_JOINTS``) of a sensor ([`fosmc.scenario.SensorSpec`][fosmc.scenario.SensorSpec]),
    an estimator ([`fosmc.estimator.EstimatorSpec`][fosmc.estimator.EstimatorSpec]), n joints
    and these settings."""
    h, est = control_dt, estimator
    lp = np.empty(LP_JOINTS + 2 * n)
    lp[LoopParam.REAL_SENSOR] = float(not sensor.exact)
    lp[LoopParam.DELAY] = sensor.delay
    lp[LP_JOINTS : LP_JOINTS + n] = sensor.resolution(n)
    lp[LP_JOINTS + n : LP_JOINTS + 2 * n] = sensor.measurement_variance(n)
    lp[LoopParam.NO_VELOCITY] = float(sensor.velocity == "none")
    lp[LoopParam.ESTIMATOR] = est.code
    lp[LoopParam.ALPHA] = est.alpha(h)
    lp[LoopParam.QA] = (est.accel_noise or 0.0) ** 2
    lp[LoopParam.QW] = (est.disturbance_noise or 0.0) ** 2
    lp[LoopParam.LIPSCHITZ] = est.lipschitz or 0.0
    lp[LoopParam.PREDICT] = float(est.predict_delay)
    lp[LoopParam.USES_MODEL] = float(est.uses_model)
    lp[LoopParam.RATE] = math.inf if rate_limit is None else rate_limit * h
    lp[LoopParam.PERIOD] = h
    lp[LoopParam.MAX_STATE] = max_abs_state
    lp[LoopParam.MAX_TAU] = max_abs_torque
    return lp


def actuator_state(lag: np.ndarray, plant_dt: float, lock_at: np.ndarray) -> np.ndarray:
    """The vector ``act`` (layout ``ACTUATOR``) at the start of a run: healthy, nothing locked
    yet, the lag's decays for time constants ``lag`` (s per joint; 0: none), each joint's lock
    sample ``lock_at`` (inf: never; fosmc.faults.lock_samples)."""
    from ..faults import lag_decays

    n = len(lag)
    half, full = lag_decays(lag, plant_dt)
    return ACTUATOR.pack(n, {"gain": np.ones(n), "decay_half": half, "decay": full, "lock_at": lock_at})


def loop_state(n: int, delay: int) -> np.ndarray:
    """The loop's own state at the start of a run (layout ``LOOP_STATE``; the delay line holds
    delay + 1 entries)."""
    return np.zeros(LOOP_STATE.size(n, rest=(delay + 1) * LINE_ENTRY * n))


class LoopSettings(NamedTuple):
    """The loop's codes and handles, fixed for a run (its float settings are in Chain.lp)."""

    hp: float  # the plant's integration step
    m: int  # plant steps per control period
    plant_code: int  # the plant's compiled-model code (fosmc.models.base)
    nominal_code: int  # the nominal model's
    hold: int  # disturbance hold (engines.step.HOLD_STAGE, HOLD_STEP)
    ref_kind: int  # the compiled reference's kind, or PRECOMPUTED
    boxed: bool  # a torque box or a rate limit acts (Logs.tau_cmd is then its own array)
    actuate: int  # with faults or a lag, fosmc.engines.step.actuate's handle (plant_period is then
    # actuated_period); 0 without
    shared: bool  # the closed-form path (fosmc.engines.compiled): plant_period is not called
    law: int  # handles (fosmc._jit.handle): the law's kernel, ...
    plant_mass_bias: int  # ... the plant's mass_bias, ...
    nominal_mass_bias: int  # ... the nominal model's, ...
    nominal_coriolis: int  # ... its Coriolis kernel (NO_CORIOLIS: the law does not read C0), ...
    plant_period: int  # ... fosmc.engines.step.plant_period (0 on the shared path), ...
    estimate: int  # ... the estimator's estimate (0 without one) ...
    record: int  # ... and its record of the applied torque (0 unless lp's USES_MODEL)


class LawArrays(NamedTuple):
    P: np.ndarray  # the law's parameters (fosmc.controllers.layout)
    L: np.ndarray  # its layout table and codes
    S: np.ndarray  # its state, advanced by every step
    X: np.ndarray  # its input/output vector (layout IO)


class Chain(NamedTuple):
    """The actuator and the sensor between law and plant."""

    limit: np.ndarray  # (n,) the torque box (inf: none)
    lp: np.ndarray  # LoopParam
    ls: np.ndarray  # LOOP_STATE
    act: np.ndarray  # ACTUATOR (unread unless LoopSettings.actuate)
    faults: np.ndarray  # (F, 4): fosmc.faults.fault_table ((0, 4) without faults)


class Models(NamedTuple):
    """The compiled-form parameters of the two models (fosmc.models.base.CompiledForm)."""

    plant: np.ndarray  # the true dynamics
    nominal: np.ndarray  # the controller's model


class Inputs(NamedTuple):
    """What the loop reads at every sample, from row k0 of the run on."""

    rp: np.ndarray  # the compiled reference's parameters
    td_all: np.ndarray  # (2 m N + 1, n): tau_d at every plant step's start and middle
    noise_q: np.ndarray  # (N + 1, n), or (0, n) without noise
    noise_dq: np.ndarray


class Logs(NamedTuple):
    """Every signal the loop writes, time-major, row k = sample k0 + k."""

    q: np.ndarray
    dq: np.ndarray
    qd: np.ndarray  # (with a precomputed reference, its samples: read, not written)
    dqd: np.ndarray
    ddqd: np.ndarray  # (0, n) for a compiled reference
    e1: np.ndarray
    tau: np.ndarray
    tau_cmd: np.ndarray  # tau itself without a box
    tau_del: np.ndarray  # the delivered torque at t_k (tau itself unless LoopSettings.actuate)
    s: np.ndarray
    e2: np.ndarray
    xi: np.ndarray
    q_hat: np.ndarray  # what the law read as q (the estimate); (0, n) without an estimator
    dq_hat: np.ndarray


class Scratch(NamedTuple):
    """Working memory of the plant step."""

    rk_w: np.ndarray  # (8, n) RK4 stages
    rk_M: np.ndarray  # (n, n) mass matrix
    held: np.ndarray  # (3, n) disturbance rows held over a step
    sub: np.ndarray  # (4, n) the state over the plant steps of one period


def scratch(n: int) -> Scratch:
    return Scratch(np.empty((8, n)), np.empty((n, n)), np.empty((3, n)), np.empty((4, n)))
