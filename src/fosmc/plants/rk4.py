"""Classical RK4 over one integration step: q'' = M(q)^-1 (tau + tau_d(t) - C(q, q') q' - G(q)).

``tau`` is held over the step; ``tau_d`` is evaluated at the stage times t, t + h/2, t + h
(rows 0, 1, 2 of ``td``), so the disturbance enters continuously.

A plant declares what the engines may do with it: ``compiled_form`` (its model's
[`CompiledForm`][fosmc.models.base.CompiledForm], or None when it is stepped from Python) and
``disturbance_holds`` (``stage``: tau_d at the RK4 stage times; ``step``: tau_d(t_k) held).
"""

from __future__ import annotations

import functools

import numpy as np

from ..faults import impact, locked_acceleration
from ..models.base import RigidBodyModel, compiled_form_of, forward_dynamics
from .kernels import step_plant


class RK4Plant:
    """RK4 on any RigidBodyModel through numpy (the path for engines that cannot be compiled).

    Uses the model's own ``forward_dynamics(q, dq, tau)`` where it has one (Pinocchio's ABA),
    else solves M qdd = tau - bias."""

    compiled_form = None
    disturbance_holds = ("stage", "step")

    def __init__(self, model: RigidBodyModel):
        self.model = model
        fd = getattr(model, "forward_dynamics", None)
        self._fd = fd if fd is not None else functools.partial(forward_dynamics, model)

    def step(self, q, dq, tau, td, h, q_out, dq_out, locked=None) -> None:
        """One RK4 step; ``locked`` (a 0/1 mask, fosmc.faults): those joints held."""
        fd = self._fd if locked is None else functools.partial(self._held, locked)
        f = lambda qq, vv, d: (vv, fd(qq, vv, tau + d))  # noqa: E731
        k1q, k1v = f(q, dq, td[0])
        k2q, k2v = f(q + 0.5 * h * k1q, dq + 0.5 * h * k1v, td[1])
        k3q, k3v = f(q + 0.5 * h * k2q, dq + 0.5 * h * k2v, td[1])
        k4q, k4v = f(q + h * k3q, dq + h * k3v, td[2])
        q_out[:] = q + h / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
        dq_out[:] = dq + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)

    def _mass_bias(self, q, dq):
        n = self.model.n
        M, b = np.empty((n, n)), np.empty(n)
        self.model.mass_and_bias(q, dq, M, b)
        return M, b

    def _held(self, locked, q, dq, force):
        M, b = self._mass_bias(q, dq)
        return locked_acceleration(M, force - b, locked)

    def lock(self, q, dq, locked) -> None:
        """dq <- the velocity after the joints ``locked`` stop (fosmc.faults.impact)."""
        dq[:] = impact(self._mass_bias(q, dq)[0], dq, locked)


class CompiledPlant:
    """The compiled RK4 step of a model with a compiled form (the closed-form two-link arm, or
    a [`CompiledModel`][fosmc.models.compiled.CompiledModel]): the kernel the compiled loop runs."""

    disturbance_holds = ("stage", "step")

    def __init__(self, model):
        form = compiled_form_of(model)
        if form is None:
            raise TypeError(f"{type(model).__name__} has no compiled form; use RK4Plant")
        self.model = model
        self.compiled_form = form
        n = model.n
        self._scratch = (np.empty((8, n)), np.empty((n, n)))

    def step(self, q, dq, tau, td, h, q_out, dq_out) -> None:
        f = self.compiled_form
        step_plant(f.code, f.handle, f.params, q, dq, tau, td, h, q_out, dq_out, *self._scratch)


def make_plant(model: RigidBodyModel):
    """The fastest plant available for ``model``: compiled where it has a compiled form."""
    return CompiledPlant(model) if compiled_form_of(model) is not None else RK4Plant(model)
