"""Classical RK4 over one control step: q'' = M(q)^-1 (tau + tau_d(t) - C(q, q') q' - G(q)).

``tau`` is held over the step; ``tau_d`` is evaluated at the stage times t, t + h/2, t + h
(rows 0, 1, 2 of ``td``), so the disturbance enters continuously.
"""

from __future__ import annotations

import functools

import numpy as np

from .._jit import kernel
from ..loop import model_rk4
from ..models.base import RigidBodyModel, forward_dynamics
from ..models.compiled import CompiledModel
from ..models.two_link import TwoLinkArm, two_link_rk4


class RK4Plant:
    """RK4 on any RigidBodyModel through numpy (the path for engines that cannot be compiled).

    Uses the model's own ``forward_dynamics(q, dq, tau)`` where it has one (Pinocchio's ABA),
    else solves M qdd = tau - bias."""

    def __init__(self, model: RigidBodyModel):
        self.model = model
        fd = getattr(model, "forward_dynamics", None)
        self._fd = fd if fd is not None else functools.partial(forward_dynamics, model)

    def step(self, q, dq, tau, td, h, q_out, dq_out) -> None:
        fd = self._fd
        f = lambda qq, vv, d: (vv, fd(qq, vv, tau + d))  # noqa: E731
        k1q, k1v = f(q, dq, td[0])
        k2q, k2v = f(q + 0.5 * h * k1q, dq + 0.5 * h * k1v, td[1])
        k3q, k3v = f(q + 0.5 * h * k2q, dq + 0.5 * h * k2v, td[1])
        k4q, k4v = f(q + h * k3q, dq + h * k3v, td[2])
        q_out[:] = q + h / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
        dq_out[:] = dq + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)


class CompiledTwoLinkPlant:
    """The same RK4 step for the two-link arm, compiled."""

    def __init__(self, model: TwoLinkArm):
        self.model = model
        self._p = model.packed

    def step(self, q, dq, tau, td, h, q_out, dq_out) -> None:
        two_link_rk4(self._p, q, dq, tau, td, h, q_out, dq_out)


@kernel
def _model_rk4_step(mass_bias, p, q, dq, tau, td, h, q_out, dq_out, w, Mw):
    model_rk4(mass_bias, p, q, dq, tau, td, h, q_out, dq_out, w, Mw)


class CompiledModelPlant:
    """RK4 for a CompiledModel through its callback: the kernel the compiled loop uses."""

    def __init__(self, model: CompiledModel):
        self.model = model

    def scratch(self) -> tuple[np.ndarray, np.ndarray]:
        n = self.model.n
        return np.empty((8, n)), np.empty((n, n))

    def step(self, q, dq, tau, td, h, q_out, dq_out) -> None:
        _model_rk4_step(self.model.callback, self.model.packed, q, dq, tau, td, h, q_out, dq_out, *self.scratch())


def make_plant(model: RigidBodyModel):
    """The fastest plant available for ``model``."""
    if isinstance(model, TwoLinkArm):
        return CompiledTwoLinkPlant(model)
    if isinstance(model, CompiledModel):
        return CompiledModelPlant(model)
    return RK4Plant(model)
