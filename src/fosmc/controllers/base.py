"""What every controller shares: options, the explicit state, and the step interface.

A controller is immutable (gains, nominal model, fractional design). Its working data lives in
a :class:`ControllerState` that the caller creates with ``init_state()`` and passes to every
``step``; copy it to save a run, replace it to reset.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import GainError, ShapeError
from ..fractional.operator import METHODS, FractionalOperator, design
from ..signed_power import SWITCHING_CODES
from .kernels import WORK_ROWS, control_step


@dataclass(frozen=True)
class ControllerOptions:
    """Implementation choices that are not gains of the paper.

    switching: ``sign`` (the paper), ``sat`` or ``tanh`` with ``boundary_layer`` width.
    fractional_method: see :mod:`fosmc.fractional.operator`. caputo: use the Caputo derivative
    in the control law (breaks D = dI/dt when the first sample is nonzero; the paper uses RL).
    """

    switching: str = "sign"
    boundary_layer: float = 0.0
    fractional_method: str = "soe"
    caputo: bool = False
    soe_tolerance: float = 1e-8

    def __post_init__(self) -> None:
        if self.switching not in SWITCHING_CODES:
            raise GainError("switching", self.switching, f"one of {sorted(SWITCHING_CODES)}")
        if self.switching != "sign" and not self.boundary_layer > 0:
            raise GainError("boundary_layer", self.boundary_layer, f"0 < boundary_layer (needed by '{self.switching}')")
        if self.fractional_method not in METHODS:
            raise GainError("fractional_method", self.fractional_method, f"one of {sorted(METHODS)}")
        if not 0 < self.soe_tolerance < 1e-2:
            raise GainError("soe_tolerance", self.soe_tolerance, "0 < soe_tolerance < 0.01")

    @property
    def switching_code(self) -> int:
        return SWITCHING_CODES[self.switching]


@dataclass
class ControllerState:
    """Working data of one run. ``counter`` is the number of steps taken."""

    frac: np.ndarray
    frac_caputo: np.ndarray
    z: np.ndarray
    g_prev: np.ndarray
    xi: np.ndarray
    x0: np.ndarray
    counter: np.ndarray
    work: np.ndarray = field(repr=False)
    M0: np.ndarray = field(repr=False)
    b0: np.ndarray = field(repr=False)

    def copy(self) -> "ControllerState":
        return ControllerState(**{k: v.copy() for k, v in self.__dict__.items()})


@dataclass(frozen=True)
class StepOutput:
    tau: np.ndarray
    s: np.ndarray
    e2: np.ndarray
    xi: np.ndarray


class ControllerBase:
    """Shared construction: the fractional design and the state layout."""

    kind: str = ""
    label: str = ""
    law: int = 0  # kernels.INTEGRAL_SURFACE or kernels.AFTFOSMC_LAW
    adaptive: bool = True
    _g: np.ndarray
    _eta: np.ndarray

    def __init__(self, nominal, options: ControllerOptions, *, order: float, dt: float, horizon: float):
        if not (dt > 0 and math.isfinite(dt)):
            raise GainError("dt", dt, "0 < dt")
        self.nominal = nominal
        self.n = int(nominal.n)
        self.options = options
        self.dt = float(dt)
        self.horizon = float(horizon)
        self.operator: FractionalOperator = design(
            order, self.dt, self.horizon + 2 * self.dt, method=options.fractional_method, tolerance=options.soe_tolerance
        )

    def _initial_xi(self) -> np.ndarray:
        raise NotImplementedError

    def init_state(self) -> ControllerState:
        n, op = self.n, self.operator
        return ControllerState(
            frac=op.init_state(n),
            frac_caputo=op.init_state(n) if self.options.caputo else op.init_state(0),
            z=np.zeros((2, n)),
            g_prev=np.zeros((2, n)),
            xi=self._initial_xi(),
            x0=np.zeros(n),
            counter=np.zeros(1),
            work=np.zeros((WORK_ROWS, n)),
            M0=np.zeros((n, n)),
            b0=np.zeros(n),
        )

    def kernel_args(self) -> tuple:
        """The fixed leading arguments of kernels.control_step for this controller."""
        o, op = self.options, self.operator
        return (self.law, self._g, self._eta, self.adaptive, o.switching_code, o.boundary_layer, self.dt,
                o.caputo, op.code, op.params)

    @functools.cached_property
    def _args(self) -> tuple:
        return self.kernel_args()

    def step_into(self, state: ControllerState, q, dq, qd, dqd, ddqd, tau, s, e2, xi) -> None:
        """One control step writing tau, s, e2 and the estimates used (xi) into the given arrays."""
        st = state
        self.nominal.mass_and_bias(q, dq, st.M0, st.b0)
        control_step(*self._args, st.frac, st.frac_caputo, st.z, st.g_prev, st.xi, st.x0, st.counter, st.work,
                     q, dq, qd, dqd, ddqd, st.M0, st.b0, tau, s, e2, xi)

    def step(self, state: ControllerState, q, dq, qd, dqd, ddqd) -> StepOutput:
        """One control step at the measured (q, dq) and the reference sample (qd, dqd, ddqd)."""
        n = self.n
        out = StepOutput(np.empty(n), np.empty(n), np.empty(n), np.empty(3))
        args = []
        for name, a in (("q", q), ("dq", dq), ("qd", qd), ("dqd", dqd), ("ddqd", ddqd)):
            a = np.ascontiguousarray(a, dtype=float)
            if a.shape != (n,):  # the compiled kernels do no bounds checks
                raise ShapeError(f"{name} must have shape ({n},) for a {n}-joint controller, got {a.shape}")
            args.append(a)
        if state.frac.shape[0] != n:
            raise ShapeError(f"state belongs to a {state.frac.shape[0]}-joint controller, this one has {n} joints")
        self.step_into(state, *args, out.tau, out.s, out.e2, out.xi)
        return out

    def t1_bound(self) -> float | None:
        """Reaching-time bound T1 of eq. (23), where the law has one (fixed-time reaching)."""
        return None

    def step_size_check(self, dt: float) -> str | None:
        """A message when ``dt`` is in the region where the sampled loop rings or diverges."""
        return None
