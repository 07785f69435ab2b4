"""The paper's planar two-link arm (Section 5, Table 2), angles from the horizontal, gravity -y.

    M11 = m1 r1^2 + m2 (l1^2 + r2^2) + 2 m2 l1 r2 cos q2 + J1 + J2
    M12 = M21 = m2 r2^2 + m2 l1 r2 cos q2 + J2,   M22 = m2 r2^2 + J2
    h = m2 l1 r2 sin q2,   C = [[-h dq2, -h (dq1 + dq2)], [h dq1, 0]]
    G1 = (m1 r1 + m2 l1) g cos q1 + m2 r2 g cos(q1 + q2),   G2 = m2 r2 g cos(q1 + q2)

The paper prints M11 with ``m1 (r1^2 + l1^2)`` in place of ``m2 (l1^2 + r2^2)``; that typo is
available as ``m11="printed"`` for sensitivity runs (kinetic energy of link 2 needs m2).

A plant model may carry joint friction (``viscous``, ``coulomb``, ``coulomb_smoothing``): it is
added to the bias, b = C dq + G + viscous dq + coulomb sign(dq), or coulomb tanh(dq / eps) on a
joint whose smoothing eps is > 0. Nominal models have none.

As rigid links (``links()``), link i has its frame at joint i, x along the link, z along the
joint axis, gravity along -y: the frame of ``examples/paper-arm``'s URDF and MJCF.
"""

from __future__ import annotations

import math

from dataclasses import dataclass, field

import numpy as np
from .._jit import kernel

from ..errors import ConfigError
from .base import TWO_LINK, CompiledForm, check_vector
from .uncertainty import Friction, Inertial, Uncertainty

M11_VARIANTS = ("corrected", "printed")


@kernel(inline=True)
def two_link_terms(q0, q1):
    """The arm's configuration terms: cos q2, sin q2, cos q1, cos(q1 + q2) (joints numbered from
    1 as in the paper, q0 and q1 here). M, C and G depend on q only through them."""
    return np.cos(q1), np.sin(q1), np.cos(q0), np.cos(q0 + q1)


@kernel(inline=True)
def _coulomb(fc, v, eps):
    """fc sign(v), or the smooth model fc tanh(v / eps) for eps > 0."""
    if eps > 0.0:
        return fc * math.tanh(v / eps)
    return fc * np.sign(v)


@kernel(inline=True)
def two_link_mass_bias_terms(p, c2, s2, c1, c12, dq, M, b):
    """M (2x2) and b = C dq + G from the configuration terms (two_link_terms) and dq."""
    m1, m2, l1, r1, r2, J1, J2, g, printed = p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8]
    if printed != 0.0:
        m11_const = m1 * r1 * r1 + m1 * (r1 * r1 + l1 * l1)
    else:
        m11_const = m1 * r1 * r1 + m2 * (l1 * l1 + r2 * r2)
    M[0, 0] = m11_const + 2.0 * m2 * l1 * r2 * c2 + J1 + J2
    M[0, 1] = m2 * r2 * r2 + m2 * l1 * r2 * c2 + J2
    M[1, 0] = M[0, 1]
    M[1, 1] = m2 * r2 * r2 + J2
    h = m2 * l1 * r2 * s2
    b[0] = -h * (2.0 * dq[0] * dq[1] + dq[1] * dq[1]) + (m1 * r1 + m2 * l1) * g * c1 + m2 * r2 * g * c12
    b[1] = h * dq[0] * dq[0] + m2 * r2 * g * c12
    b[0] += p[9] * dq[0] + _coulomb(p[11], dq[0], p[13])
    b[1] += p[10] * dq[1] + _coulomb(p[12], dq[1], p[14])


@kernel
def two_link_coriolis(p, q, dq, C):
    """C(q, dq) = [[-h dq2, -h (dq1 + dq2)], [h dq1, 0]], h = m2 l1 r2 sin q2 (Christoffel's)."""
    h = p[1] * p[2] * p[4] * math.sin(q[1])
    C[0, 0] = -h * dq[1]
    C[0, 1] = -h * (dq[0] + dq[1])
    C[1, 0] = h * dq[0]
    C[1, 1] = 0.0


@kernel(inline=True)
def two_link_mass_bias(p, q, dq, M, b):
    """Fill M (2x2) and b = C dq + G for packed parameters p (see TwoLinkArm.packed)."""
    c2, s2, c1, c12 = two_link_terms(q[0], q[1])
    two_link_mass_bias_terms(p, c2, s2, c1, c12, dq, M, b)


@kernel(inline=True)
def _accel_terms(p, c2, s2, c1, c12, v0, v1, u0, u1):
    """Joint accelerations M^-1 (u - C v - G) from the configuration terms, as scalars."""
    m1, m2, l1, r1, r2, J1, J2, g, printed = p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8]
    if printed != 0.0:
        m11_const = m1 * r1 * r1 + m1 * (r1 * r1 + l1 * l1)
    else:
        m11_const = m1 * r1 * r1 + m2 * (l1 * l1 + r2 * r2)
    M00 = m11_const + 2.0 * m2 * l1 * r2 * c2 + J1 + J2
    M01 = m2 * r2 * r2 + m2 * l1 * r2 * c2 + J2
    M11 = m2 * r2 * r2 + J2
    h = m2 * l1 * r2 * s2
    g12 = m2 * r2 * g * c12
    r0 = u0 - (-h * (2.0 * v0 * v1 + v1 * v1) + (m1 * r1 + m2 * l1) * g * c1 + g12
               + p[9] * v0 + _coulomb(p[11], v0, p[13]))
    r1_ = u1 - (h * v0 * v0 + g12 + p[10] * v1 + _coulomb(p[12], v1, p[14]))
    det = M00 * M11 - M01 * M01
    return (M11 * r0 - M01 * r1_) / det, (M00 * r1_ - M01 * r0) / det


@kernel(inline=True)
def _accel(p, q0, q1, v0, v1, u0, u1):
    """Joint accelerations M^-1 (u - C v - G) at (q, v), as scalars (2-DOF closed form)."""
    c2, s2, c1, c12 = two_link_terms(q0, q1)
    return _accel_terms(p, c2, s2, c1, c12, v0, v1, u0, u1)


@kernel(inline=True)
def two_link_rk4_terms(p, c2, s2, c1, c12, q, dq, tau, td, h, q_out, dq_out):
    """two_link_rk4 given the configuration terms of q (its first stage)."""
    q0, q1, v0, v1 = q[0], q[1], dq[0], dq[1]
    ua0, ua1 = tau[0] + td[0, 0], tau[1] + td[0, 1]
    ub0, ub1 = tau[0] + td[1, 0], tau[1] + td[1, 1]
    uc0, uc1 = tau[0] + td[2, 0], tau[1] + td[2, 1]
    hh = 0.5 * h
    a10, a11 = _accel_terms(p, c2, s2, c1, c12, v0, v1, ua0, ua1)
    v20, v21 = v0 + hh * a10, v1 + hh * a11
    a20, a21 = _accel(p, q0 + hh * v0, q1 + hh * v1, v20, v21, ub0, ub1)
    v30, v31 = v0 + hh * a20, v1 + hh * a21
    a30, a31 = _accel(p, q0 + hh * v20, q1 + hh * v21, v30, v31, ub0, ub1)
    v40, v41 = v0 + h * a30, v1 + h * a31
    a40, a41 = _accel(p, q0 + h * v30, q1 + h * v31, v40, v41, uc0, uc1)
    q_out[0] = q0 + h / 6.0 * (v0 + 2.0 * v20 + 2.0 * v30 + v40)
    q_out[1] = q1 + h / 6.0 * (v1 + 2.0 * v21 + 2.0 * v31 + v41)
    dq_out[0] = v0 + h / 6.0 * (a10 + 2.0 * a20 + 2.0 * a30 + a40)
    dq_out[1] = v1 + h / 6.0 * (a11 + 2.0 * a21 + 2.0 * a31 + a41)


@kernel(inline=True)
def two_link_rk4(p, q, dq, tau, td, h, q_out, dq_out):
    """One classical RK4 step of length h with tau held and tau_d = td[0], td[1], td[2] at
    t, t+h/2, t+h, on scalars (no scratch arrays)."""
    c2, s2, c1, c12 = two_link_terms(q[0], q[1])
    two_link_rk4_terms(p, c2, s2, c1, c12, q, dq, tau, td, h, q_out, dq_out)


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
    viscous: tuple[float, float] = (0.0, 0.0)
    coulomb: tuple[float, float] = (0.0, 0.0)
    coulomb_smoothing: tuple[float, float] = (0.0, 0.0)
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
        for name in ("viscous", "coulomb", "coulomb_smoothing"):
            v = getattr(self, name)
            if len(v) != 2 or not all(x >= 0 for x in v):
                raise ConfigError(f"{name} = {v!r} is out of range: must be 2 values >= 0")
        packed = np.array(
            [*self.masses, self.l1, self.r1, self.r2, self.J1, self.J2, self.g, float(self.m11 == "printed"),
             *self.viscous, *self.coulomb, *self.coulomb_smoothing]
        )
        packed.setflags(write=False)
        object.__setattr__(self, "_packed", packed)

    @property
    def packed(self) -> np.ndarray:
        """Parameters as the float vector the compiled kernels take."""
        return self._packed  # type: ignore[attr-defined]

    def with_masses(self, masses: tuple[float, float]) -> "TwoLinkArm":
        """The same arm with other link masses and no friction (how nominal models are made)."""
        return TwoLinkArm(tuple(masses), self.l1, self.r1, self.r2, self.J1, self.J2, self.g, self.m11)

    @property
    def friction(self) -> Friction:
        return Friction(tuple(self.viscous), tuple(self.coulomb), tuple(self.coulomb_smoothing))

    def links(self) -> list[Inertial]:
        """The two links as rigid bodies (the planar model only uses mass, com x and I_zz)."""
        return [
            Inertial(m, np.array([r, 0.0, 0.0]), np.diag([J / 2, J / 2, J]))
            for m, r, J in ((self.masses[0], self.r1, self.J1), (self.masses[1], self.r2, self.J2))
        ]

    def with_links(self, links: list[Inertial], friction: Friction | None = None) -> "TwoLinkArm":
        """The arm with other link inertials; a centre of mass off the link axis (com y != 0)
        or a tilted inertia has no place in this planar model and is rejected."""
        for i, b in enumerate(links):
            if abs(b.com[1]) > 1e-12 or abs(b.inertia[0, 2]) > 1e-12 or abs(b.inertia[1, 2]) > 1e-12:
                raise ConfigError(f"link {i + 1}: the planar two-link model needs the centre of mass on the link "
                                  f"axis (com y = 0) and no products of inertia with z; use a URDF/MJCF model")
        f = friction or self.friction
        return TwoLinkArm((links[0].mass, links[1].mass), self.l1, float(links[0].com[0]), float(links[1].com[0]),
                          float(links[0].inertia[2, 2]), float(links[1].inertia[2, 2]), self.g, self.m11,
                          f.viscous, f.coulomb, f.smoothing_of(2))

    def with_friction(self, friction: Friction) -> "TwoLinkArm":
        """The same arm with this joint friction in its bias (a controller's nominal friction)."""
        return TwoLinkArm(self.masses, self.l1, self.r1, self.r2, self.J1, self.J2, self.g, self.m11,
                          tuple(friction.viscous), tuple(friction.coulomb), friction.smoothing_of(2))

    def perturbed(self, u: Uncertainty) -> "TwoLinkArm":
        """The true arm for ``u``. The planar model keeps only the along-link (x) part of each
        centre-of-mass shift; the payload's centre must lie on the axis of link 2 (y = 0)."""
        draw = u.draw(2)
        draw.com_shift[:, 1:] = 0.0
        links = draw.apply(self.links())
        if (p := u.payload()) is not None:
            links[-1] = links[-1].fused(p)
        return self.with_links(links, u.friction(2))

    def mass_and_bias(self, q, dq, M_out, b_out) -> None:
        two_link_mass_bias(self.packed, q, dq, M_out, b_out)

    @property
    def compiled_form(self) -> CompiledForm:
        """Inlined into the compiled loops as closed-form kernels (no handle needed)."""
        return CompiledForm(TWO_LINK, self.packed)

    def _eval(self, q, dq) -> tuple[np.ndarray, np.ndarray]:
        M, b = np.empty((2, 2)), np.empty(2)
        two_link_mass_bias(self.packed, check_vector("q", q, 2), check_vector("dq", dq, 2), M, b)
        return M, b

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        return self._eval(q, np.zeros(2))[0]

    def gravity(self, q: np.ndarray) -> np.ndarray:
        return self._eval(q, np.zeros(2))[1]

    def bias(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return self._eval(q, dq)[1]

    def coriolis_matrix(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        q, dq = check_vector("q", q, 2), check_vector("dq", dq, 2)
        m2, l1, r2 = self.masses[1], self.l1, self.r2
        h = m2 * l1 * r2 * np.sin(q[1])
        return np.array([[-h * dq[1], -h * (dq[0] + dq[1])], [h * dq[0], 0.0]])
