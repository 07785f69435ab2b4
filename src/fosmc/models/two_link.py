"""The paper's planar two-link arm (SPEC section 6.1), angles from the horizontal, gravity -y.

    M11 = m1 r1^2 + m2 (l1^2 + r2^2) + 2 m2 l1 r2 cos q2 + J1 + J2
    M12 = M21 = m2 r2^2 + m2 l1 r2 cos q2 + J2,   M22 = m2 r2^2 + J2
    h = m2 l1 r2 sin q2,   C = [[-h dq2, -h (dq1 + dq2)], [h dq1, 0]]
    G1 = (m1 r1 + m2 l1) g cos q1 + m2 r2 g cos(q1 + q2),   G2 = m2 r2 g cos(q1 + q2)

The paper prints M11 with ``m1 (r1^2 + l1^2)`` in place of ``m2 (l1^2 + r2^2)``; that typo is
available as ``m11="printed"`` for sensitivity runs (kinetic energy of link 2 needs m2).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..errors import ConfigError

M11_VARIANTS = ("corrected", "printed")


@njit(cache=True, nogil=True)
def two_link_mass_bias(p, q, dq, M, b):
    """Fill M (2x2) and b = C dq + G for packed parameters p (see TwoLinkArm.packed)."""
    m1, m2, l1, r1, r2, J1, J2, g, printed = p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8]
    c2 = np.cos(q[1])
    s2 = np.sin(q[1])
    if printed != 0.0:
        m11_const = m1 * r1 * r1 + m1 * (r1 * r1 + l1 * l1)
    else:
        m11_const = m1 * r1 * r1 + m2 * (l1 * l1 + r2 * r2)
    M[0, 0] = m11_const + 2.0 * m2 * l1 * r2 * c2 + J1 + J2
    M[0, 1] = m2 * r2 * r2 + m2 * l1 * r2 * c2 + J2
    M[1, 0] = M[0, 1]
    M[1, 1] = m2 * r2 * r2 + J2
    h = m2 * l1 * r2 * s2
    c12 = np.cos(q[0] + q[1])
    b[0] = -h * (2.0 * dq[0] * dq[1] + dq[1] * dq[1]) + (m1 * r1 + m2 * l1) * g * np.cos(q[0]) + m2 * r2 * g * c12
    b[1] = h * dq[0] * dq[0] + m2 * r2 * g * c12


RK4_ROWS = 12  # scratch rows of two_link_rk4
_U, _K1A, _K2A, _K3A, _K4A, _QS, _VS, _K2V, _K3V, _K4V, _B = range(11)


@njit(cache=True, nogil=True)
def _accel(p, q, dq, tau, out, M, b):
    two_link_mass_bias(p, q, dq, M, b)
    r0 = tau[0] - b[0]
    r1 = tau[1] - b[1]
    det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
    out[0] = (M[1, 1] * r0 - M[0, 1] * r1) / det
    out[1] = (M[0, 0] * r1 - M[1, 0] * r0) / det


@njit(cache=True, nogil=True)
def two_link_rk4(p, q, dq, tau, td, h, q_out, dq_out, w, M):
    """One classical RK4 step of length h with tau held and tau_d = td[0], td[1], td[2] at
    t, t+h/2, t+h. ``w`` (RK4_ROWS x 2) and ``M`` (2 x 2) are scratch."""
    u, b = w[_U], w[_B]
    k1a, k2a, k3a, k4a = w[_K1A], w[_K2A], w[_K3A], w[_K4A]
    qs, vs, k2v, k3v, k4v = w[_QS], w[_VS], w[_K2V], w[_K3V], w[_K4V]
    for i in range(2):
        u[i] = tau[i] + td[0, i]
    _accel(p, q, dq, u, k1a, M, b)
    for i in range(2):
        qs[i] = q[i] + 0.5 * h * dq[i]
        k2v[i] = dq[i] + 0.5 * h * k1a[i]
        u[i] = tau[i] + td[1, i]
    _accel(p, qs, k2v, u, k2a, M, b)
    for i in range(2):
        qs[i] = q[i] + 0.5 * h * k2v[i]
        k3v[i] = dq[i] + 0.5 * h * k2a[i]
    _accel(p, qs, k3v, u, k3a, M, b)
    for i in range(2):
        qs[i] = q[i] + h * k3v[i]
        k4v[i] = dq[i] + h * k3a[i]
        u[i] = tau[i] + td[2, i]
    _accel(p, qs, k4v, u, k4a, M, b)
    for i in range(2):
        q_out[i] = q[i] + h / 6.0 * (dq[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i])
        dq_out[i] = dq[i] + h / 6.0 * (k1a[i] + 2.0 * k2a[i] + 2.0 * k3a[i] + k4a[i])


@dataclass(frozen=True)
class TwoLinkArm:
    """Closed-form 2-DOF arm; defaults are Table 2 of the paper with the true masses m^ = (0.5, 1.5)."""

    masses: tuple[float, float] = (0.5, 1.5)
    l1: float = 1.0
    r1: float = 0.5
    r2: float = 0.85
    J1: float = 5.0
    J2: float = 5.0
    g: float = 9.8
    m11: str = "corrected"
    n: int = field(default=2, init=False)
    joint_names: tuple[str, ...] = field(default=("joint1", "joint2"), init=False)

    def __post_init__(self) -> None:
        if len(self.masses) != 2:
            raise ConfigError(f"plant.masses must hold 2 values, got {len(self.masses)}")
        for name, v in (("masses[0]", self.masses[0]), ("masses[1]", self.masses[1]), ("J1", self.J1), ("J2", self.J2)):
            if not v > 0:
                raise ConfigError(f"{name} = {v!r} is out of range: must be > 0")
        for name, v in (("l1", self.l1), ("r1", self.r1), ("r2", self.r2), ("g", self.g)):
            if not v >= 0:
                raise ConfigError(f"{name} = {v!r} is out of range: must be >= 0")
        if self.m11 not in M11_VARIANTS:
            raise ConfigError(f"m11 = {self.m11!r} is not one of {M11_VARIANTS}")
        packed = np.array(
            [*self.masses, self.l1, self.r1, self.r2, self.J1, self.J2, self.g, float(self.m11 == "printed")]
        )
        packed.setflags(write=False)
        object.__setattr__(self, "_packed", packed)

    @property
    def packed(self) -> np.ndarray:
        """Parameters as the float vector the compiled kernels take."""
        return self._packed  # type: ignore[attr-defined]

    def with_masses(self, masses: tuple[float, float]) -> "TwoLinkArm":
        return TwoLinkArm(tuple(masses), self.l1, self.r1, self.r2, self.J1, self.J2, self.g, self.m11)

    def mass_and_bias(self, q, dq, M_out, b_out) -> None:
        two_link_mass_bias(self.packed, q, dq, M_out, b_out)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        M = np.empty((2, 2))
        two_link_mass_bias(self.packed, np.asarray(q, float), np.zeros(2), M, np.empty(2))
        return M

    def gravity(self, q: np.ndarray) -> np.ndarray:
        b = np.empty(2)
        two_link_mass_bias(self.packed, np.asarray(q, float), np.zeros(2), np.empty((2, 2)), b)
        return b

    def bias(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        b = np.empty(2)
        two_link_mass_bias(self.packed, np.asarray(q, float), np.asarray(dq, float), np.empty((2, 2)), b)
        return b

    def coriolis_matrix(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        m2, l1, r2 = self.masses[1], self.l1, self.r2
        h = m2 * l1 * r2 * np.sin(q[1])
        return np.array([[-h * dq[1], -h * (dq[0] + dq[1])], [h * dq[0], 0.0]])
