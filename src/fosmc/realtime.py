"""A controller for real-time loops: ``tau = rt.step(t, q, dq)``, one compiled call per sample.

The step runs the same pieces as a simulation: the law's kernel on its own P, L and S vectors
(:mod:`fosmc.controllers.layout`) with the input/output vector X, the compiled reference, and
the nominal model (compiled where it has a compiled form; otherwise evaluated from Python into X
first, e.g. Pinocchio or MuJoCo with n joints). A call allocates no arrays: the returned torque
is an internal buffer that the next call overwrites (copy it to keep it). Call ``step`` once per
control period ``control_dt`` (the fractional memory assumes a uniform grid); ``t`` sets the reference
sample. ``save()``/``restore()`` snapshot the state, ``reset()`` returns to t = 0. Needs a
compiled reference.

>>> import numpy as np
>>> from fosmc.config import load_config
>>> from fosmc.build import build_scenario
>>> sc = build_scenario(load_config("paper"))
>>> rt = RealTimeController(sc.controller, sc.reference)
>>> tau = rt.step(0.0, np.array([0.5, 2.0]), np.zeros(2))
"""

from __future__ import annotations

import numpy as np

from ._jit import at, call_law, kernel, view1, view2
from .controllers.layout import IO, IO_AT
from .engines.bundles import PYTHON_NOMINAL, Ids
from .engines.step import saturate, step_ids
from .errors import OptionError, ShapeError
from .scenario import torque_box
from .models.base import compiled_form_of
from .plants.kernels import mass_bias
from .references import reference_eval
from .slots import N, REST, Slot, VectorLayout, fixed

# the controller's working vector W: what save() returns and restore() takes
RT_WORK = VectorLayout("real-time work", (
    Slot("steps", fixed(1), "steps taken"),
    Slot("tau_prev", N, "the last returned torque (rate limit; 0 before the first step)"),
    Slot("law_state", REST, "the law's state S"),
))
RT_AT = RT_WORK.at


@kernel
def rt_step(ids, P, L, W, X, R, p_nom, limit, rate_h, t, q, dq, tau, tau_cmd):
    """W (layout RT_WORK); X the law's input/output vector; R the reference; the command
    clipped to [-limit, limit] and to the last torque +- rate_h (the loops' ``saturate``;
    rate_h = rate_limit * control_dt, inf: none) is the torque returned."""
    n = L[0]
    A = IO_AT
    xq, xdq = at(A.q, n), at(A.dq, n)
    for i in range(n):
        X[xq + i] = q[i]
        X[xdq + i] = dq[i]
    reference_eval(ids[Ids.REF_KIND], R, t, view1(X, at(A.qd, n), n), view1(X, at(A.dqd, n), n),
                   view1(X, at(A.ddqd, n), n))
    if ids[Ids.NOMINAL_CODE] != PYTHON_NOMINAL:
        mass_bias(ids[Ids.NOMINAL_CODE], ids[Ids.NOMINAL], p_nom, view1(X, xq, n), view1(X, xdq, n),
                  view2(X, at(A.M0, n), n, n), view1(X, at(A.b0, n), n))
    law_state = at(RT_AT.law_state, n)
    call_law(ids[Ids.LAW], P, L, view1(W, law_state, W.shape[0] - law_state), X)
    W[at(RT_AT.steps, n)] += 1.0
    xtau = at(A.tau, n)
    for i in range(n):
        tau[i] = X[xtau + i]
    saturate(0, view2(tau, 0, 1, n), view2(tau_cmd, 0, 1, n), limit, rate_h, view1(W, at(RT_AT.tau_prev, n), n))


class RealTimeController:
    """Allocation-free ``step(t, q, dq) -> tau`` around an existing controller and reference;
    ``torque_limit`` (one value or one per joint, N m) and ``rate_limit`` (N m/s) bound the
    returned torque as the loops' actuator does (the rate from tau = 0 before the first step),
    and ``tau_cmd`` is then the law's command. A law built with the implicit discretisation
    projects onto its own box (``[actuator]`` of its config) before this.

    The measurement chain of the simulations (``[sensor]``: delay, quantisation, differenced
    velocity, noise) is not modelled here: on hardware q and dq come from the real sensors."""

    def __init__(self, controller, reference, *, torque_limit=None, rate_limit=None):
        if not hasattr(reference, "packed"):
            raise TypeError(f"RealTimeController needs a compiled reference; {type(reference).__name__} has none")
        n = controller.n
        ref_kind, rp = reference.packed()
        form = compiled_form_of(controller.nominal)
        self._nominal = None if form is not None else controller.nominal
        self._ids = step_ids(ref_kind, form, controller.handle)
        self._P, self._L = controller.P, controller.L
        self._R = np.ascontiguousarray(rp, dtype=float)
        self._p_nom = np.zeros(1) if form is None else form.params
        S0 = controller.layout.S0
        self._W0 = RT_WORK.pack(n, {"law_state": S0}, rest=S0.size)
        self._W = self._W0.copy()
        self._X = np.zeros(IO.size(n))
        self._M0, self._b0 = IO.view(self._X, "M0", n), IO.view(self._X, "b0", n)
        self._tau = np.zeros(n)
        self._tau_cmd = np.zeros(n)
        self._limit = torque_box(torque_limit, n)
        if rate_limit is not None and not (isinstance(rate_limit, (int, float)) and 0 < rate_limit < np.inf):
            raise OptionError("rate_limit", rate_limit, "> 0 (N m/s), finite")
        self._rate_h = np.inf if rate_limit is None else float(rate_limit) * controller.control_dt
        self._shape = (n,)
        self.n = n
        self.control_dt = controller.control_dt

    def step(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Torque at time t for the measured (q, dq) (float64 arrays of shape (n,)); buffer reused."""
        # the compiled step does no bounds checks, so shapes are checked here (about 0.1 us)
        if q.shape != self._shape or dq.shape != self._shape:
            raise ShapeError(f"q and dq must have shape {self._shape}, got {q.shape} and {dq.shape}")
        if self._nominal is not None:
            self._nominal.mass_and_bias(q, dq, self._M0, self._b0)
        rt_step(self._ids, self._P, self._L, self._W, self._X, self._R, self._p_nom, self._limit, self._rate_h, t, q, dq,
                self._tau, self._tau_cmd)
        return self._tau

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
    def steps(self) -> int:
        return int(RT_WORK.view(self._W, "steps", self.n)[0])

    def reset(self) -> None:
        self._W[:] = self._W0

    def save(self) -> np.ndarray:
        return self._W.copy()

    def restore(self, snapshot: np.ndarray) -> None:
        if snapshot.shape != self._W.shape:
            raise ValueError(f"snapshot must have shape {self._W.shape}, got {snapshot.shape}")
        self._W[:] = snapshot
