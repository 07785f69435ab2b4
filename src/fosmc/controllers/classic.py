"""What the classic (integer-order) baselines share: scalar gains read from prefixed keys
(``controller.ctc_kp``, ``controller.sta_k1``, ...; the prefix keeps one flat ``[controller]``
table unambiguous across laws), the nominal inverse-dynamics form tau = M0 a + b0 of the
commanded acceleration a, and one kernel layout (``Params``, ``State``), unpacked by
``C.classic_blocks`` (`fosmc.controllers.classic_blocks`).

Laws without adaptive estimates log xi = 0; the adaptive ones (asmc, asta) log the adapted gain
of joints 1-3 there. Laws without the paper's e2 log NaN there.
"""

from __future__ import annotations

import enum
from typing import ClassVar

import numpy as np

from ..slots import pack_fields
from .implicit import actuator_limits
from .law import Controller


class Params(enum.IntEnum):
    GAINS = 0  # the gains dataclass's fields in order (each law's field_slots enum)
    STEP = 1  # [h]
    LIMITS = 2  # (n,) torque limits, inf where none (read by laws with reads_actuator)


class State(enum.IntEnum):
    V = 0  # (n,) the law's integrator (super-twisting's v), zeros for the others
    SATURATED = 1  # (n,) 1 where the last torque was clipped (anti-windup)
    TANGENT = 2  # (3, n) kept by implicit_blocks.reaching
    WORK = 3  # (3, n) scratch
    COUNTER = 4  # (1,) steps taken
    GAIN = 5  # (n,) the adapted gain of the adaptive laws (asmc, asta), zeros for the others


class ClassicLaw(Controller):
    """A classic baseline: ``gains_class`` (a frozen dataclass with range checks and
    ``packed()``) read under ``key_prefix``."""

    gains_class: ClassVar[type]
    key_prefix: ClassVar[str] = ""
    reads_actuator: ClassVar[bool] = False
    adaptive = False

    def __init__(self, nominal, gains=None, *, control_dt: float, horizon: float, torque_limit=None,
                 rate_limit: float | None = None):
        super().__init__(nominal, control_dt=control_dt, horizon=horizon)
        self.gains = self.gains_class() if gains is None else gains
        self.torque_limit, self.rate_limit = actuator_limits(torque_limit, rate_limit, self.n)

    @classmethod
    def from_config(cls, keys):
        return {"gains": keys.build(cls.gains_class, key_prefix=cls.key_prefix)}

    def parameters(self):
        return {Params.GAINS: pack_fields(self.gains), Params.STEP: np.array([self.control_dt]),
                Params.LIMITS: self.torque_limit}

    def initial_state(self):
        n = self.n
        return {State.V: np.zeros(n), State.SATURATED: np.zeros(n), State.TANGENT: np.zeros((3, n)),
                State.WORK: np.zeros((3, n)), State.COUNTER: np.zeros(1), State.GAIN: self.initial_gain()}

    def initial_gain(self) -> np.ndarray:
        """The adapted gain at t = 0 (the adaptive laws' k0; zeros for the others)."""
        return np.zeros(self.n)
