"""A controller for real-time loops: ``tau = rt.step(t, q, dq)``, one compiled call per sample.

The step runs the same pieces as a simulation: the law's kernel on its own P, L and S vectors
(:mod:`fosmc.controllers.layout`) with the input/output vector X, the compiled reference, and
the nominal model (compiled where it has a compiled form; otherwise evaluated from Python into X
first, e.g. Pinocchio or MuJoCo with n joints). A call allocates no arrays: the returned torque
is an internal buffer that the next call overwrites (copy it to keep it). Call ``step`` once per
control period ``dt`` (the fractional memory assumes a uniform grid); ``t`` sets the reference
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

from ._jit import call_law, handle_array, kernel, view1, view2
from .engines.step import saturate
from .controllers.layout import io_size
from .errors import OptionError, ShapeError
from .scenario import torque_box
from .models.base import compiled_form_of
from .plants.kernels import mass_bias
from .references import reference_eval

# I: [reference kind, nominal code (-1: evaluated from Python), law handle, nominal handle]
_REF, _NOMINAL, _LAW, _NOMINAL_HANDLE = range(4)
PYTHON_NOMINAL = -1


@kernel
def rt_step(I, P, L, W, X, R, p_nom, limit, rate_h, t, q, dq, tau, tau_cmd):
    """W = [the law's S, steps taken]; X the law's input/output vector; R the reference; the
    command clipped to [-limit, limit] and to the last torque +- rate_h (the loops'
    ``saturate``; rate_h = rate_limit * dt, inf: none) is the torque returned."""
    n = L[0]
    o = 5 * n + n * n
    for i in range(n):
        X[i] = q[i]
        X[n + i] = dq[i]
    reference_eval(I[_REF], R, t, X[2 * n : 3 * n], X[3 * n : 4 * n], X[4 * n : 5 * n])
    if I[_NOMINAL] != PYTHON_NOMINAL:
        mass_bias(I[_NOMINAL], I[_NOMINAL_HANDLE], p_nom, X[0:n], X[n : 2 * n],
                  view2(X, 5 * n, n, n), X[o : o + n])
    call_law(I[_LAW], P, L, W[: W.shape[0] - 1 - n], X)
    W[W.shape[0] - 1] += 1.0
    for i in range(n):
        tau[i] = X[o + n + i]
    saturate(0, view2(tau, 0, 1, n), view2(tau_cmd, 0, 1, n), limit, rate_h, view1(W, W.shape[0] - 1 - n, n))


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
        self._I = handle_array([ref_kind, PYTHON_NOMINAL if form is None else form.code, controller.handle,
                                0 if form is None else form.handle])
        self._P, self._L = controller.P, controller.L
        self._R = np.ascontiguousarray(rp, dtype=float)
        self._p_nom = np.zeros(1) if form is None else form.params
        # [the law's S, the last applied torque (rate limit), steps taken]
        self._W0 = np.concatenate([controller.layout.S0, np.zeros(n), [0.0]])
        self._W = self._W0.copy()
        self._X = np.zeros(io_size(n))
        o = 5 * n + n * n
        self._M0 = self._X[5 * n : o].reshape(n, n)
        self._b0 = self._X[o : o + n]
        self._out = o + n
        self._tau = np.zeros(n)
        self._tau_cmd = np.zeros(n)
        self._limit = torque_box(torque_limit, n)
        if rate_limit is not None and not (isinstance(rate_limit, (int, float)) and 0 < rate_limit < np.inf):
            raise OptionError("rate_limit", rate_limit, "> 0 (N m/s), finite")
        self._rate_h = np.inf if rate_limit is None else float(rate_limit) * controller.dt
        self._shape = (n,)
        self.n = n
        self.dt = controller.dt

    def step(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Torque at time t for the measured (q, dq) (float64 arrays of shape (n,)); buffer reused."""
        # the compiled step does no bounds checks, so shapes are checked here (about 0.1 us)
        if q.shape != self._shape or dq.shape != self._shape:
            raise ShapeError(f"q and dq must have shape {self._shape}, got {q.shape} and {dq.shape}")
        if self._nominal is not None:
            self._nominal.mass_and_bias(q, dq, self._M0, self._b0)
        rt_step(self._I, self._P, self._L, self._W, self._X, self._R, self._p_nom, self._limit, self._rate_h, t, q, dq,
                self._tau, self._tau_cmd)
        return self._tau

    @property
    def tau_cmd(self) -> np.ndarray:
        """The law's command at the last step (the returned torque is it inside the torque box)."""
        return self._tau_cmd.copy()

    @property
    def s(self) -> np.ndarray:
        n, o = self.n, self._out
        return self._X[o + n : o + 2 * n].copy()

    @property
    def xi(self) -> np.ndarray:
        """Robust-gain estimates used by the last step."""
        n, o = self.n, self._out
        return self._X[o + 3 * n : o + 3 * n + 3].copy()

    @property
    def steps(self) -> int:
        return int(self._W[-1])

    def reset(self) -> None:
        self._W[:] = self._W0

    def save(self) -> np.ndarray:
        return self._W.copy()

    def restore(self, snapshot: np.ndarray) -> None:
        if snapshot.shape != self._W.shape:
            raise ValueError(f"snapshot must have shape {self._W.shape}, got {snapshot.shape}")
        self._W[:] = snapshot
