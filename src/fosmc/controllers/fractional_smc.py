"""What the fractional sliding-mode laws (FoIFxTSM, AFoIFxTSM, R-A, AFTFOSMC R-B) share: the
RL operator pair at the control period, the switching and operator options, the adaptive law,
and one layout of their kernel's vectors (``Codes``, ``Params``, ``State``), which the kernels
unpack with ``K.fractional_smc_blocks`` ([`fosmc.controllers.blocks`][fosmc.controllers.blocks]).
"""

from __future__ import annotations

import enum

import numpy as np

from .._lazy import lazy_module
from .implicit import MATRICES, Discretization, actuator_limits, check_implicit
from .law import Controller, _kernel_of
from .options import ControllerOptions

K = lazy_module("fosmc.controllers.blocks")


class Codes(enum.IntEnum):
    ADAPTIVE = 0
    SWITCHING = 1
    CAPUTO = 2
    METHOD = 3


class Params(enum.IntEnum):
    GAINS = 0  # SurfaceGains.packed() layout
    ETA = 1
    STEP = 2  # StepSlot: [h, boundary_layer]
    FRACTIONAL = 3  # the operator design's parameter vector
    IMPLICIT = 4  # implicit_blocks' parameters (empty for the explicit discretisation)
    LIMITS = 5  # (n,) torque limits the implicit law projects onto (empty for the explicit one)


class StepSlot(enum.IntEnum):
    H = 0  # the control period (s)
    BOUNDARY_LAYER = 1  # controller.boundary_layer


class State(enum.IntEnum):
    FRAC = 0  # (n, state_size) operator history of e2
    FRAC_CAPUTO = 1  # (n or 0, state_size) history of e2 - e2(0), with caputo only
    Z = 2  # (2, n) integrals of e2^[alpha1], e2^[alpha2]
    G_PREV = 3  # (2, n) their integrands at the previous step
    XI = 4  # (3,) robust-gain estimates (fixed bounds for FoIFxTSM)
    X0 = 5  # (n,) e2(0), with caputo only
    COUNTER = 6  # (1,) steps taken
    WORK = 7  # (WORK_ROWS, n) scratch
    # the implicit discretisation's (empty for the explicit one):
    GOVERNOR = 8  # (2, n) the reference governor's offset and its rate
    SATURATED = 9  # (n,) 1 where the last torque was on a bound of the box
    TAU_PREV = 10  # (n,) the last torque (rate limit)
    PROBE = 11  # (n, state_size) a copy of the operator history (methods other than soe)
    IWORK = 12  # (implicit_blocks.MATRICES + 3 n, n): scratch, and the reaching tangent


class FractionalSMC(Controller):
    """What the fractional sliding-mode laws share: the RL operator pair of order ``order`` at
    the control period, the options, and the state of [`State`][fosmc.controllers.fractional_smc.State]."""

    adaptive: bool = True
    implicit_kernel = None  # the step of discretization = "implicit", for the laws that have one
    reads_actuator = False  # the builder passes [actuator] torque_limit and rate_limit to the law

    def __init__(self, nominal, options: ControllerOptions | None, *, order: float, control_dt: float, horizon: float,
                 discretization: Discretization | None = None, torque_limit=None, rate_limit: float | None = None):
        from ..fractional.operator import design

        super().__init__(nominal, control_dt=control_dt, horizon=horizon)
        self.options = options or ControllerOptions()
        self.discretization = discretization or Discretization()
        check_implicit(self.options, self.discretization)
        o = self.options
        self.operator = design(order, self.control_dt, self.horizon + 2 * self.control_dt, method=o.fractional_method,
                               tolerance=o.soe_tolerance, memory=o.fractional_memory)
        self.torque_limit, self.rate_limit = actuator_limits(torque_limit, rate_limit, self.n)

    @property
    def implicit(self) -> bool:
        return self.discretization.implicit

    def kernel_function(self):
        if not self.implicit:
            return super().kernel_function()
        return _kernel_of(type(self), "implicit_kernel")

    def _gains_vector(self) -> np.ndarray:
        raise NotImplementedError

    def _rates(self) -> np.ndarray:
        return np.asarray(self.adaptation.rates(), dtype=float)

    def _initial_xi(self) -> np.ndarray:
        return np.array(self.adaptation.xi0, dtype=float)

    def codes(self):
        o = self.options
        return {Codes.ADAPTIVE: int(self.adaptive), Codes.SWITCHING: o.switching_code, Codes.CAPUTO: int(o.caputo),
                Codes.METHOD: self.operator.code}

    def parameters(self):
        implicit = self.implicit
        return {Params.GAINS: self._gains_vector(), Params.ETA: self._rates(),
                Params.STEP: np.array([{StepSlot.H: self.control_dt, StepSlot.BOUNDARY_LAYER: self.options.boundary_layer}[k]
                                       for k in StepSlot]), Params.FRACTIONAL: self.operator.params,
                Params.IMPLICIT: (self.discretization.packed(self.operator.integral_weight(), self.rate_limit)
                                  if implicit else np.zeros(0)),
                Params.LIMITS: self.torque_limit if implicit else np.zeros(0)}

    def initial_state(self):
        n, op = self.n, self.operator
        return {State.FRAC: op.init_state(n), State.FRAC_CAPUTO: op.init_state(n if self.options.caputo else 0),
                State.Z: np.zeros((2, n)), State.G_PREV: np.zeros((2, n)), State.XI: self._initial_xi(),
                State.X0: np.zeros(n), State.COUNTER: np.zeros(1), State.WORK: np.zeros((K.WORK_ROWS, n)),
                **self._implicit_state()}

    def _implicit_state(self):
        n, on = self.n, self.implicit
        probe = (n if on and self.operator.method != "soe" else 0, self.operator.state_size)
        return {State.GOVERNOR: np.zeros((2 if on else 0, n)), State.SATURATED: np.zeros(n if on else 0),
                State.TAU_PREV: np.zeros(n if on else 0), State.PROBE: np.zeros(probe),
                State.IWORK: np.zeros((MATRICES + 3 * n if on else 0, n))}
