"""What the fractional sliding-mode laws (FoIFxTSM, AFoIFxTSM, R-A, AFTFOSMC R-B) share: the
RL operator pair at the control period, the switching and operator options, the adaptive law,
and one layout of their kernel's vectors (``Codes``, ``Params``, ``State``), which the kernels
unpack with ``K.fractional_smc_blocks`` (:mod:`fosmc.controllers.blocks`).
"""

from __future__ import annotations

import enum

import numpy as np

from .._lazy import lazy_module
from .law import Controller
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
    STEP = 2  # [h, boundary_layer]
    FRACTIONAL = 3  # the operator design's parameter vector


class State(enum.IntEnum):
    FRAC = 0  # (n, state_size) operator history of e2
    FRAC_CAPUTO = 1  # (n or 0, state_size) history of e2 - e2(0), with caputo only
    Z = 2  # (2, n) integrals of e2^[alpha1], e2^[alpha2]
    G_PREV = 3  # (2, n) their integrands at the previous step
    XI = 4  # (3,) robust-gain estimates (fixed bounds for FoIFxTSM)
    X0 = 5  # (n,) e2(0), with caputo only
    COUNTER = 6  # (1,) steps taken
    WORK = 7  # (WORK_ROWS, n) scratch


class FractionalSMC(Controller):
    """What the fractional sliding-mode laws share: the RL operator pair of order ``order`` at
    the control period, the options, and the state of :class:`State`."""

    adaptive: bool = True

    def __init__(self, nominal, options: ControllerOptions | None, *, order: float, dt: float, horizon: float):
        from ..fractional.operator import design

        super().__init__(nominal, dt=dt, horizon=horizon)
        self.options = options or ControllerOptions()
        o = self.options
        self.operator = design(order, self.dt, self.horizon + 2 * self.dt, method=o.fractional_method,
                               tolerance=o.soe_tolerance)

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
        return {Params.GAINS: self._gains_vector(), Params.ETA: self._rates(),
                Params.STEP: np.array([self.dt, self.options.boundary_layer]), Params.FRACTIONAL: self.operator.params}

    def initial_state(self):
        n, op = self.n, self.operator
        return {State.FRAC: op.init_state(n), State.FRAC_CAPUTO: op.init_state(n if self.options.caputo else 0),
                State.Z: np.zeros((2, n)), State.G_PREV: np.zeros((2, n)), State.XI: self._initial_xi(),
                State.X0: np.zeros(n), State.COUNTER: np.zeros(1), State.WORK: np.zeros((K.WORK_ROWS, n))}
