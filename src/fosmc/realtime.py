"""A controller for real-time loops: ``tau = rt.step(t, q, dq)``, one compiled call per sample.

The step runs the same pieces as a simulation: the estimator (if any) on the measured q, the
law's kernel on its own P, L and S vectors ([`fosmc.controllers.layout`][fosmc.controllers.layout]) with the
input/output vector X, the compiled reference, the nominal model (compiled where it has a
compiled form; otherwise evaluated from Python into X, e.g. Pinocchio or MuJoCo with n joints)
and the actuator's box. A call allocates no arrays: the returned torque is an internal buffer
that the next call overwrites (copy it to keep it). Call ``step`` once per control period
``control_dt`` (the fractional memory and the estimator assume a uniform grid); ``t`` sets the
reference sample. ``save()``/``restore()`` snapshot the state, ``reset()`` returns to t = 0.
Needs a compiled reference.

[`RealTimeController.from_config`][fosmc.realtime.RealTimeController.from_config] builds the controller of a config
as deployed: its law, reference, torque box and rate limit, and its ``[estimator]`` (with the ``[sensor]`` settings
the estimator reads: the delay of the measurement, the encoder step, the noise); then ``step(t, q)`` takes the
measured q alone.

>>> import numpy as np
>>> from fosmc.config import load_config
>>> from fosmc.build import build_scenario
>>> sc = build_scenario(load_config("paper"))
>>> rt = RealTimeController(sc.controller, sc.reference)
>>> tau = rt.step(0.0, np.array([0.5, 2.0]), np.zeros(2))
>>> arm = RealTimeController.from_config("hardware")  # the estimator makes dq from q
>>> tau = arm.step(0.0, np.array([0.5, 2.0]))
>>> bool(abs(tau).max() <= 40.0)
True
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from ._jit import at, call_law, kernel, view1, view2
from .controllers.layout import IO, IO_AT
from .engines.bundles import PYTHON_NOMINAL, Ids, LoopParam, loop_params, loop_state
from .engines.estimate import estimate, record_acceleration
from .engines.step import nominal_coriolis, saturate, step_ids, tau_prev
from .errors import OptionError, ShapeError
from .estimator import EstimatorSpec
from .models.base import compiled_form_of
from .plants.kernels import mass_bias
from .references import reference_eval
from .scenario import ActuatorSpec, SensorSpec
from .slots import REST, Slot, VectorLayout, fixed

# the controller's working vector W (with the loop state ls: what save() returns and restore() takes)
RT_WORK = VectorLayout("real-time work", (
    Slot("steps", fixed(1), "steps taken"),
    Slot("law_state", REST, "the law's state S"),
))
RT_AT = RT_WORK.at


@kernel
def rt_measure(W, X, lp, ls, q, dq):
    """The measured q (and dq: zeros where there is no velocity signal) into X, then the
    estimator's estimate in their place."""
    n = q.shape[0]
    xq, xdq = at(IO_AT.q, n), at(IO_AT.dq, n)
    for i in range(n):
        X[xq + i] = q[i]
        X[xdq + i] = dq[i]
    if lp[LoopParam.ESTIMATOR] != 0.0:
        estimate(int(W[at(RT_AT.steps, n)]), n, X, lp, ls)


@kernel
def rt_control(ids, P, L, W, X, R, p_nom, limit, lp, ls, t, tau, tau_cmd):
    """Reference, nominal model (unless evaluated from Python), law and actuator box at the
    estimate in X; W (layout RT_WORK), ls (the loop state: the rate limit's last torque, the
    estimator). The command clipped to [-limit, limit] and to the last torque +- rate (the
    loops' ``saturate``) is the torque returned."""
    n = L[0]
    A = IO_AT
    xq, xdq = at(A.q, n), at(A.dq, n)
    reference_eval(ids[Ids.REF_KIND], R, t, view1(X, at(A.qd, n), n), view1(X, at(A.dqd, n), n),
                   view1(X, at(A.ddqd, n), n))
    if ids[Ids.NOMINAL_CODE] != PYTHON_NOMINAL:
        mass_bias(ids[Ids.NOMINAL_CODE], ids[Ids.NOMINAL], p_nom, view1(X, xq, n), view1(X, xdq, n),
                  view2(X, at(A.M0, n), n, n), view1(X, at(A.b0, n), n))
        nominal_coriolis(ids[Ids.CORIOLIS], p_nom, X, n)
    law_state = at(RT_AT.law_state, n)
    call_law(ids[Ids.LAW], P, L, view1(W, law_state, W.shape[0] - law_state), X)
    xtau = at(A.tau, n)
    for i in range(n):
        tau[i] = X[xtau + i]
    saturate(0, view2(tau, 0, 1, n), view2(tau_cmd, 0, 1, n), limit, lp[LoopParam.RATE], tau_prev(ls, n))
    kg = int(W[at(RT_AT.steps, n)])
    if lp[LoopParam.USES_MODEL] != 0.0:
        record_acceleration(kg, tau, X, lp, ls)
    W[at(RT_AT.steps, n)] += 1.0


@kernel
def rt_step(ids, P, L, W, X, R, p_nom, limit, lp, ls, t, q, dq, tau, tau_cmd):
    """rt_measure then rt_control, in one call (a nominal model with a compiled form)."""
    rt_measure(W, X, lp, ls, q, dq)
    rt_control(ids, P, L, W, X, R, p_nom, limit, lp, ls, t, tau, tau_cmd)


class PackedController(NamedTuple):
    """The arrays a RealTimeController runs on (what ``fosmc export c`` prints into C)."""

    P: np.ndarray  # the law's parameters, layout table and initial state (fosmc.controllers.layout)
    L: np.ndarray
    S0: np.ndarray
    ref_kind: int  # the compiled reference's kind and parameters (fosmc.references)
    R: np.ndarray
    p_nom: np.ndarray  # the nominal model's compiled-form parameters ([0] for a model evaluated from Python)
    limit: np.ndarray  # (n,) the torque box, inf where none
    lp: np.ndarray  # the loop's settings (fosmc.engines.bundles.LoopParam)
    ls0: np.ndarray  # the loop's state at t = 0 (LOOP_STATE)


class RealTimeController:
    """Allocation-free ``step(t, q, dq) -> tau`` around an existing controller and reference.

    ``torque_limit`` (one value or one per joint, N m) and ``rate_limit`` (N m/s) bound the
    returned torque as the loops' actuator does (the rate from tau = 0 before the first step),
    and ``tau_cmd`` is then the law's command. A law built with the implicit discretisation
    projects onto its own box (``[actuator]`` of its config) before this.

    ``estimator`` ([`fosmc.estimator.EstimatorSpec`][fosmc.estimator.EstimatorSpec]; None: none) makes the q and dq the
    law reads from the measured q; it needs the sensor's ``delay`` (whole control periods
    between the measurement and now), ``q_resolution`` and ``noise_q`` (its measurement
    variance; each one value or one per joint). With an estimator, ``step(t, q)`` without dq is the usual call. The sensor
    itself (quantisation, delay) is the hardware's: it is not modelled here."""

    def __init__(self, controller, reference, *, torque_limit=None, rate_limit=None,
                 estimator: EstimatorSpec | None = None, delay: int = 0,
                 q_resolution: float | Sequence[float] = 0.0, noise_q: float | Sequence[float] = 0.0):
        if not hasattr(reference, "packed"):
            raise TypeError(f"RealTimeController needs a compiled reference; {type(reference).__name__} has none")
        n = controller.n
        ref_kind, rp = reference.packed()
        form = compiled_form_of(controller.nominal)
        self._nominal = None if form is not None else controller.nominal
        self._ids = step_ids(ref_kind, form, controller.handle, uses_coriolis=controller.uses_coriolis)
        self._P, self._L = controller.P, controller.L
        self._R = np.ascontiguousarray(rp, dtype=float)
        self._p_nom = np.zeros(1) if form is None else form.params
        S0 = controller.layout.S0
        self._W0 = RT_WORK.pack(n, {"law_state": S0}, rest=S0.size)
        self._W = self._W0.copy()
        self._X = np.zeros(IO.size(n))
        self._xq, self._xdq = IO.view(self._X, "q", n), IO.view(self._X, "dq", n)
        self._M0, self._b0 = IO.view(self._X, "M0", n), IO.view(self._X, "b0", n)
        self._C0 = IO.view(self._X, "C0", n) if controller.uses_coriolis else None
        self._tau = np.zeros(n)
        self._tau_cmd = np.zeros(n)
        self._no_dq = np.zeros(n)
        # the run's own specs check these (and name them as their config keys)
        actuator = ActuatorSpec(torque_limit=torque_limit, rate_limit=rate_limit)
        sensor = SensorSpec(delay=delay, q_resolution=q_resolution, noise_q=noise_q)  # lengths: loop_params
        self._limit = actuator.limits(n)
        if estimator is not None and not isinstance(estimator, EstimatorSpec):
            raise OptionError("estimator", estimator, "an EstimatorSpec or None")
        self.estimator = estimator or EstimatorSpec()
        self._lp = loop_params(controller.control_dt, sensor, self.estimator, n, rate_limit=rate_limit)
        self._ls0 = loop_state(n, delay)
        self._ls = self._ls0.copy()
        self._shape = (n,)
        self.n = n
        self.control_dt = controller.control_dt

    @classmethod
    def from_config(cls, cfg) -> "RealTimeController":
        """The controller of ``cfg`` (a [`fosmc.config.Config`][fosmc.config.Config] or a config name/path) as
        it would run on the arm: law, reference, torque box and rate limit, estimator."""
        from .build import build_scenario
        from .config import Config, load_config

        return cls.from_scenario(build_scenario(cfg if isinstance(cfg, Config) else load_config(cfg)))

    @classmethod
    def from_scenario(cls, sc) -> "RealTimeController":
        """The controller of a built [`fosmc.scenario.Scenario`][fosmc.scenario.Scenario], as ``from_config`` makes
        it."""
        spec = sc.spec
        act, sensor = spec.actuator, spec.sensor
        return cls(sc.controller, sc.reference, torque_limit=act.torque_limit, rate_limit=act.rate_limit,
                   estimator=spec.estimator, delay=sensor.delay, q_resolution=sensor.q_resolution,
                   noise_q=sensor.noise_q)

    def step(self, t: float, q: np.ndarray, dq: np.ndarray | None = None) -> np.ndarray:
        """Torque at time t for the measured q (and dq; None: the sensor has no velocity, the
        estimator makes it) as float64 arrays of shape (n,); the buffer is reused."""
        # the compiled step does no bounds checks, so shapes are checked here (about 0.1 us)
        if dq is None:
            if self.estimator.kind == "none":
                raise OptionError("dq", None, "a measured velocity (shape (n,))",
                                  reason="is needed without an estimator: the law reads q and dq as given")
            dq = self._no_dq
        if q.shape != self._shape or dq.shape != self._shape:
            raise ShapeError(f"q and dq must have shape {self._shape}, got {q.shape} and {dq.shape}")
        if self._nominal is None:  # (no tuple of the arguments: building one costs more than the step's law)
            rt_step(self._ids, self._P, self._L, self._W, self._X, self._R, self._p_nom, self._limit, self._lp, self._ls,
                    t, q, dq, self._tau, self._tau_cmd)
        else:  # the nominal model at the estimate, from Python, between the two halves
            rt_measure(self._W, self._X, self._lp, self._ls, q, dq)
            self._nominal.mass_and_bias(self._xq, self._xdq, self._M0, self._b0)
            if self._C0 is not None:
                self._C0[:] = self._nominal.coriolis_matrix(self._xq, self._xdq)
            rt_control(self._ids, self._P, self._L, self._W, self._X, self._R, self._p_nom, self._limit, self._lp,
                       self._ls, t, self._tau, self._tau_cmd)
        return self._tau

    def packed(self) -> PackedController:
        """Copies of the arrays this controller runs on."""
        return PackedController(self._P.copy(), self._L.copy(), RT_WORK.view(self._W0, "law_state", self.n).copy(),
                                int(self._ids[Ids.REF_KIND]), self._R.copy(), np.array(self._p_nom), self._limit.copy(), self._lp.copy(),
                                self._ls0.copy())

    @property
    def tau_cmd(self) -> np.ndarray:
        """The law's command at the last step (the returned torque is it inside the torque box)."""
        return self._tau_cmd.copy()

    @property
    def s(self) -> np.ndarray:
        return IO.view(self._X, "s", self.n).copy()

    @property
    def xi(self) -> np.ndarray:
        """Robust-gain estimates used by the last step."""
        return IO.view(self._X, "xi", self.n).copy()

    @property
    def q_hat(self) -> np.ndarray:
        """The q the law read at the last step (the estimate; the measured q without an estimator)."""
        return self._xq.copy()

    @property
    def dq_hat(self) -> np.ndarray:
        return self._xdq.copy()

    @property
    def steps(self) -> int:
        return int(RT_WORK.view(self._W, "steps", self.n)[0])

    def reset(self) -> None:
        self._W[:] = self._W0
        self._ls[:] = self._ls0

    def save(self) -> np.ndarray:
        """The controller's whole state (the law's, the estimator's, the last torque) as one vector."""
        return np.concatenate([self._W, self._ls])

    def restore(self, snapshot: np.ndarray) -> None:
        size = self._W.size + self._ls.size
        if snapshot.shape != (size,):
            raise ValueError(f"snapshot must have shape ({size},), got {snapshot.shape}")
        self._W[:] = snapshot[: self._W.size]
        self._ls[:] = snapshot[self._W.size :]
