"""What the sampled-data loop reads and writes, named: the bundles the compiled loop takes, and
the layouts of its two small vectors (imports nothing heavy; the loops' kernels read these
names as compile-time constants).

* :class:`LoopParam`: the sensor's and actuator's settings vector ``lp``
  (:meth:`fosmc.scenario.RunSpec.loop_params`);
* ``LOOP_STATE``: the loop's own state vector ``ls``, carried across chunks
  (:meth:`fosmc.scenario.RunSpec.loop_state`);
* the bundles of :func:`fosmc.engines.compiled.closed_loop`: :class:`LoopSettings` (scalars),
  :class:`LawArrays`, :class:`Chain` (actuator and sensor), :class:`Models`, :class:`Inputs`,
  :class:`Logs`,
  :class:`Scratch`.
"""

from __future__ import annotations

import enum
from typing import NamedTuple

import numpy as np

from ..slots import N, REST, Slot, VectorLayout, fixed


class LoopParam(enum.IntEnum):
    """Slots of ``lp``."""

    REAL_SENSOR = 0  # 1 when the measurement is not the exact state (delay, encoder, differenced velocity)
    DELAY = 1  # sensor.delay (control periods)
    Q_RESOLUTION = 2  # sensor.q_resolution (rad; 0: none)
    DIFFERENCE = 3  # 1 for sensor.velocity = "difference"
    ALPHA = 4  # the velocity low-pass coefficient (1: none)
    RATE = 5  # actuator.rate_limit times the control period (N m; inf: none)
    PERIOD = 6  # the control period h (s)
    MAX_STATE = 7  # a run stops when |q| or |dq| exceeds this ...
    MAX_TAU = 8  # ... or the law's |tau_cmd| this


class Ids(enum.IntEnum):
    """Slots of the int64 vector of codes and handles that the per-sample steps called from
    Python (the Python-driven engine, RealTimeController) take."""

    REF_KIND = 0  # the compiled reference's kind, or PRECOMPUTED
    NOMINAL_CODE = 1  # the nominal model's compiled-model code, or PYTHON_NOMINAL
    NOMINAL = 2  # its mass_bias handle (0 for PYTHON_NOMINAL)
    LAW = 3  # the law kernel's handle


PYTHON_NOMINAL = -1  # Ids.NOMINAL_CODE of a nominal model evaluated from Python


LOOP_STATE = VectorLayout("loop state", (
    Slot("tau_prev", N, "the torque applied at the last sample (rate limit; 0 before the first)"),
    Slot("q_prev", N, "the last measured q (differenced velocity)"),
    Slot("velocity", N, "the filtered differenced velocity"),
    Slot("sensed", fixed(1), "samples sensed so far"),
    Slot("line", REST, "the delay line: (sensor.delay + 1) measurements (q, dq), 2 n each"),
))
LS_AT = LOOP_STATE.at


class LoopSettings(NamedTuple):
    """The loop's codes and handles, fixed for a run (its float settings are in Chain.lp)."""

    hp: float  # the plant's integration step
    m: int  # plant steps per control period
    plant_code: int  # the plant's compiled-model code (fosmc.models.base)
    nominal_code: int  # the nominal model's
    hold: int  # disturbance hold (engines.step.HOLD_STAGE, HOLD_STEP)
    ref_kind: int  # the compiled reference's kind, or PRECOMPUTED
    boxed: bool  # a torque box or a rate limit acts (Logs.tau_cmd is then its own array)
    law: int  # handles (fosmc._jit.handle): the law's kernel, ...
    plant_mass_bias: int  # ... the plant's mass_bias, ...
    nominal_mass_bias: int  # ... and the nominal model's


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
    s: np.ndarray
    e2: np.ndarray
    xi: np.ndarray


class Scratch(NamedTuple):
    """Working memory of the plant step."""

    rk_w: np.ndarray  # (8, n) RK4 stages
    rk_M: np.ndarray  # (n, n) mass matrix
    held: np.ndarray  # (3, n) disturbance rows held over a step
    sub: np.ndarray  # (4, n) the state over the plant steps of one period


def scratch(n: int) -> Scratch:
    return Scratch(np.empty((8, n)), np.empty((n, n)), np.empty((3, n)), np.empty((4, n)))
