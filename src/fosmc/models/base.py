"""The Euler-Lagrange model protocol: M(q) qdd + C(q, qd) qd + G(q) = tau (+ tau_d).

A model is immutable. ``mass_matrix``, ``coriolis_matrix`` (the matrix C, not the vector C qd),
``gravity`` and ``bias`` (= C qd + G) are evaluated at one state; forward and inverse dynamics
follow from them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..errors import ConfigError, ShapeError

# how a compiled loop evaluates a model (CompiledForm.code)
TWO_LINK = 0  # the closed-form arm, inlined (fosmc.models.two_link)
MASS_BIAS_KERNEL = 1  # a mass_bias(p, q, dq, M, b) kernel called by address (fosmc.models.compiled)


@dataclass(frozen=True, eq=False)
class CompiledForm:
    """What a model offers a compiled loop: ``code`` (TWO_LINK or MASS_BIAS_KERNEL), its packed
    parameters and, for MASS_BIAS_KERNEL, the kernel's handle (`fosmc._jit.handle`) and its
    Coriolis kernel (``coriolis``, compiled by ``coriolis_handle`` when a law asks for C0; None:
    none; TWO_LINK has its closed form, fosmc.models.two_link.two_link_coriolis)."""

    code: int
    params: np.ndarray
    handle: int = 0
    coriolis: Any = None

    @property
    def has_coriolis(self) -> bool:
        return self.code == TWO_LINK or self.coriolis is not None

    def coriolis_handle(self) -> int:
        """The Coriolis kernel's handle, compiled on the first call (the loops call it by
        address, so a run whose law does not read C0 compiles none)."""
        from .._jit import CORIOLIS_ARGS, handle

        if self.code == TWO_LINK:
            from .two_link import two_link_coriolis

            return handle(two_link_coriolis, CORIOLIS_ARGS)
        return handle(self.coriolis, CORIOLIS_ARGS)


@runtime_checkable
class RigidBodyModel(Protocol):
    """``compiled_form`` is the model's capability to run inside a compiled loop: a
    [`CompiledForm`][fosmc.models.base.CompiledForm], or None for models evaluated from Python (Pinocchio, MuJoCo)."""

    n: int
    joint_names: tuple[str, ...]
    compiled_form: CompiledForm | None

    def mass_matrix(self, q: np.ndarray) -> np.ndarray: ...
    def coriolis_matrix(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray: ...
    def gravity(self, q: np.ndarray) -> np.ndarray: ...
    def bias(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray: ...
    def mass_and_bias(self, q: np.ndarray, dq: np.ndarray, M_out: np.ndarray, b_out: np.ndarray) -> None: ...


def compiled_form_of(obj) -> CompiledForm | None:
    """The compiled form a model or plant declares; objects that declare none (user stand-ins
    written to the protocol's methods only) are evaluated from Python."""
    return getattr(obj, "compiled_form", None)


def check_vector(name: str, x: np.ndarray, n: int) -> np.ndarray:
    """x as a contiguous float vector of shape (n,), or a ShapeError naming it."""
    x = np.ascontiguousarray(x, dtype=float)
    if x.shape != (n,):
        raise ShapeError(f"{name} must have shape ({n},) for a {n}-joint model, got {x.shape}")
    return x


def gravity_vector(gravity) -> np.ndarray:
    """``plant.gravity`` as a (3,) world-frame vector (m/s^2), or a ConfigError naming it."""
    g = np.asarray(gravity, dtype=float)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise ConfigError(f"plant.gravity must be 3 numbers (finite, world frame, m/s^2), got {g.tolist()}")
    return g


def forward_dynamics(model: RigidBodyModel, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """qdd = M(q)^-1 (tau - C(q, qd) qd - G(q))."""
    return np.linalg.solve(model.mass_matrix(q), tau - model.bias(q, dq))


def inverse_dynamics(model: RigidBodyModel, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
    """tau = M(q) qdd + C(q, qd) qd + G(q)."""
    return model.mass_matrix(q) @ ddq + model.bias(q, dq)
