"""Closed-form models written as one compiled kernel, usable inside the compiled loop.

The kernel interface is a numba function ``mass_bias(p, q, dq, M, b)`` that fills the mass
matrix ``M`` (n x n) and the bias ``b = C(q, dq) dq + G(q)`` (n,) for the parameter vector ``p``
(read-only), allocating nothing. ``CompiledModel(kernel, params, n)`` turns such a kernel into a
full [`RigidBodyModel`][fosmc.models.base.RigidBodyModel] (the Coriolis matrix, which the kernel does not
provide, comes from Christoffel symbols of finite differences of M) whose compiled form the
compiled loop calls by address, so one compiled loop (cached on disk once) serves every such
model.

Any ``numba.njit`` function with that signature will do (no caching needed):

>>> import numpy as np
>>> from numba import njit
>>> @njit
... def pendulum(p, q, dq, M, b):      # p = [m, l, g]
...     M[0, 0] = p[0] * p[1] ** 2
...     b[0] = p[0] * p[2] * p[1] * np.cos(q[0])
>>> model = CompiledModel(pendulum, [1.0, 0.5, 9.81], n=1)
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .base import MASS_BIAS_KERNEL, CompiledForm, check_vector


@dataclass(frozen=True, eq=False)
class CompiledModel:
    """A RigidBodyModel defined by a compiled ``mass_bias`` kernel and its parameter vector."""

    kernel: Callable
    params: np.ndarray
    n: int
    joint_names: tuple[str, ...] = ()
    coriolis: Callable | None = None  # a coriolis(p, q, dq, C) kernel: C exact and in the compiled loops

    def __post_init__(self) -> None:
        p = np.ascontiguousarray(self.params, dtype=float)
        p.setflags(write=False)
        object.__setattr__(self, "params", p)
        if not self.joint_names:
            object.__setattr__(self, "joint_names", tuple(f"joint{i + 1}" for i in range(self.n)))
        if len(self.joint_names) != self.n:
            raise ValueError(f"joint_names must have {self.n} entries, got {len(self.joint_names)}")

    @property
    def packed(self) -> np.ndarray:
        return self.params

    @functools.cached_property
    def compiled_form(self) -> CompiledForm:
        """The kernel compiled for the loops' argument types (on first use), called by address."""
        return CompiledForm(MASS_BIAS_KERNEL, self.params, _handle(self.kernel), self.coriolis)

    def mass_and_bias(self, q, dq, M_out, b_out) -> None:
        self.kernel(self.params, q, dq, M_out, b_out)

    def _eval(self, q, dq) -> tuple[np.ndarray, np.ndarray]:
        M, b = np.empty((self.n, self.n)), np.empty(self.n)
        self.kernel(self.params, check_vector("q", q, self.n), check_vector("dq", dq, self.n), M, b)
        return M, b

    def mass_matrix(self, q):
        return self._eval(q, np.zeros(self.n))[0]

    def gravity(self, q):
        return self._eval(q, np.zeros(self.n))[1]

    def bias(self, q, dq):
        return self._eval(q, dq)[1]

    def coriolis_matrix(self, q, dq, eps: float = 1e-6):
        """C(q, dq): the model's coriolis kernel where it has one, else
        C_ij = sum_k 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) dq_k by central differences."""
        if self.coriolis is not None:
            C = np.empty((self.n, self.n))
            self.coriolis(self.params, check_vector("q", q, self.n), check_vector("dq", dq, self.n), C)
            return C
        q = np.asarray(q, float)
        dM = [(self.mass_matrix(q + e) - self.mass_matrix(q - e)) / (2 * eps) for e in np.eye(self.n) * eps]
        dM = np.array(dM)  # dM[k, i, j] = dM_ij / dq_k
        gamma = 0.5 * (dM.transpose(1, 2, 0) + dM.transpose(1, 0, 2) - dM)  # gamma[i, j, k] = c_ijk
        return np.einsum("ijk,k->ij", gamma, np.asarray(dq, float))


@functools.cache
def _handle(kernel: Callable) -> int:
    from .._jit import MASS_BIAS_ARGS, handle

    return handle(kernel, MASS_BIAS_ARGS)
