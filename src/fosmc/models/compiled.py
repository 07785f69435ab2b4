"""Closed-form models written as one compiled kernel, usable inside the compiled loop.

The kernel interface is a numba function ``mass_bias(p, q, dq, M, b)`` that fills the mass
matrix ``M`` (n x n) and the bias ``b = C(q, dq) dq + G(q)`` (n,) for the parameter vector ``p``,
allocating nothing. ``CompiledModel(kernel, params, n)`` turns such a kernel into a full
:class:`~fosmc.models.base.RigidBodyModel` (the Coriolis matrix, which the kernel does not
provide, comes from Christoffel symbols of finite differences of M) and into a C callback
(``callback``) that the compiled loop calls through a function pointer, so one compiled loop
(cached on disk once) serves every such model.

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

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from numba import carray, cfunc, types

from .base import check_vector

CALLBACK_SIGNATURE = types.void(
    types.CPointer(types.float64), types.CPointer(types.float64), types.CPointer(types.float64),
    types.CPointer(types.float64), types.CPointer(types.float64), types.int64, types.int64,
)


def make_callback(mass_bias: Callable) -> Any:
    """A C callback (p, q, dq, M, b, n, len(p)) around a ``mass_bias`` kernel."""

    @cfunc(CALLBACK_SIGNATURE, nopython=True)
    def callback(p_ptr, q_ptr, dq_ptr, M_ptr, b_ptr, n, n_par):
        mass_bias(carray(p_ptr, (n_par,)), carray(q_ptr, (n,)), carray(dq_ptr, (n,)), carray(M_ptr, (n, n)),
                  carray(b_ptr, (n,)))

    return callback


@dataclass(frozen=True, eq=False)
class CompiledModel:
    """A RigidBodyModel defined by a compiled ``mass_bias`` kernel and its parameter vector."""

    kernel: Callable
    params: np.ndarray
    n: int
    joint_names: tuple[str, ...] = ()
    _callback: Any = field(default=None, repr=False)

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

    @property
    def callback(self) -> Any:
        """The C callback of the kernel (compiled on first use, once per model object)."""
        if self._callback is None:
            object.__setattr__(self, "_callback", make_callback(self.kernel))
        return self._callback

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
        """C_ij = sum_k 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) dq_k, by central differences."""
        q = np.asarray(q, float)
        dM = [(self.mass_matrix(q + e) - self.mass_matrix(q - e)) / (2 * eps) for e in np.eye(self.n) * eps]
        dM = np.array(dM)  # dM[k, i, j] = dM_ij / dq_k
        gamma = 0.5 * (dM.transpose(1, 2, 0) + dM.transpose(1, 0, 2) - dM)  # gamma[i, j, k] = c_ijk
        return np.einsum("ijk,k->ij", gamma, np.asarray(dq, float))
