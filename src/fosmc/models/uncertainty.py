"""Model uncertainty as data: how the true (plant) model differs from the nominal one.

The controller is built on the nominal model; the plant runs a copy changed by

* per-link mass and rotational-inertia factors ``scale * (1 + U(-a, a))``: a fixed scale (one
  value or one per link) times a seeded relative perturbation of half-width a; the centre of
  mass shifted by ``U(-c, c)`` metres per axis (in the link frame);
* a payload: a rigid body of given mass, centre (in the frame of the last link) and rotational
  inertia, fused with the last link (parallel-axis theorem);
* joint friction, ``tau_f = viscous * dq + coulomb * sign(dq)``, which only the plant feels.

`draw` makes the random numbers once, in a fixed order, so the same seed perturbs the
same link the same way whichever backend (closed form, Pinocchio, MuJoCo) holds the model.
Links are numbered like the joints: link i is the body that joint i moves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError


def _floats(name: str, x, n: int | None = None, *, nonneg: bool = False) -> tuple[float, ...]:
    if isinstance(x, (tuple, list)) and (n is None or len(x) == n) and all(type(v) in (float, int) for v in x):
        # what a config gives (a tenth of the cost of the array path below, the same floats)
        v = tuple(float(e) for e in x)
        if all(math.isfinite(e) and (not nonneg or e >= 0) for e in v):
            return v
    a = np.atleast_1d(np.asarray(x, dtype=float))
    if a.ndim != 1 or (n is not None and a.size != n):
        raise ConfigError(f"{name} must be a list of {n} numbers, got {np.shape(x)}")
    if not np.all(np.isfinite(a)) or (nonneg and np.any(a < 0)):
        raise ConfigError(f"{name} = {a.tolist()} is out of range: must be finite{' and >= 0' if nonneg else ''}")
    return tuple(float(v) for v in a)


@dataclass(frozen=True)
class Inertial:
    """Mass, centre of mass ``com`` (3,) and rotational inertia ``inertia`` (3, 3) about the
    centre of mass, all in the link frame."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray

    def fused(self, other: "Inertial") -> "Inertial":
        """The rigid union of two bodies given in the same frame."""
        m = self.mass + other.mass
        c = (self.mass * self.com + other.mass * other.com) / m

        def shifted(body: Inertial) -> np.ndarray:
            d = body.com - c
            return body.inertia + body.mass * (d @ d * np.eye(3) - np.outer(d, d))

        return Inertial(m, c, shifted(self) + shifted(other))


@dataclass(frozen=True)
class Friction:
    """Per-joint viscous (N m s/rad) and Coulomb (N m) friction of the plant; the Coulomb term is
    fc sign(dq), or fc tanh(dq / eps) on a joint whose ``smoothing`` eps (rad/s) is > 0 (empty:
    0 on every joint)."""

    viscous: tuple[float, ...]
    coulomb: tuple[float, ...]
    smoothing: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if not any(self.smoothing):  # all zeros is the sign model: one spelling of it
            object.__setattr__(self, "smoothing", ())

    @staticmethod
    def none(n: int) -> "Friction":
        return Friction((0.0,) * n, (0.0,) * n)

    @property
    def active(self) -> bool:
        return any(self.viscous) or any(self.coulomb)

    def plus(self, other: "Friction") -> "Friction":
        """Both frictions acting on each joint (the smoothing is ``other``'s where it has one)."""
        return Friction(tuple(a + b for a, b in zip(self.viscous, other.viscous)),
                        tuple(a + b for a, b in zip(self.coulomb, other.coulomb)),
                        other.smoothing or self.smoothing)

    def smoothing_of(self, n: int) -> tuple[float, ...]:
        """eps per joint (0: the sign model)."""
        return self.smoothing or (0.0,) * n

    def torque(self, dq: np.ndarray) -> np.ndarray:
        """The friction torque opposing the joint velocities (sign(0) = 0)."""
        if not any(self.smoothing):
            return np.asarray(self.viscous) * dq + np.asarray(self.coulomb) * np.sign(dq)
        eps = np.asarray(self.smoothing)
        coulomb = np.where(eps > 0, np.tanh(dq / np.where(eps > 0, eps, 1.0)), np.sign(dq))
        return np.asarray(self.viscous) * dq + np.asarray(self.coulomb) * coulomb


@dataclass(frozen=True)
class Draw:
    """One realisation: per link a mass factor, an inertia factor and a com shift (3,)."""

    mass_factor: np.ndarray
    inertia_factor: np.ndarray
    com_shift: np.ndarray

    def apply(self, links: list[Inertial]) -> list[Inertial]:
        return [
            Inertial(b.mass * self.mass_factor[i], b.com + self.com_shift[i], b.inertia * self.inertia_factor[i])
            for i, b in enumerate(links)
        ]


@dataclass(frozen=True)
class Uncertainty:
    """What separates the plant from the nominal model (see the module docstring).

    ``mass`` and ``inertia`` are relative half-widths in [0, 1); ``com`` is in metres.
    ``viscous`` and ``coulomb`` are one value for every joint or one per joint.
    """

    seed: int = 0
    mass: float = 0.0
    inertia: float = 0.0
    com: float = 0.0
    mass_scale: tuple[float, ...] = (1.0,)
    inertia_scale: tuple[float, ...] = (1.0,)
    payload_mass: float = 0.0
    payload_com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    payload_inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)
    viscous: tuple[float, ...] = (0.0,)
    coulomb: tuple[float, ...] = (0.0,)
    coulomb_smoothing: tuple[float, ...] = (0.0,)

    def __post_init__(self) -> None:
        for name in ("mass", "inertia"):
            v = getattr(self, name)
            if not 0.0 <= v < 1.0:
                raise ConfigError(f"uncertainty.{name} = {v!r} is out of range: must satisfy 0 <= {name} < 1")
        if not 0.0 <= self.com < math.inf:
            raise ConfigError(f"uncertainty.com = {self.com!r} is out of range: must be >= 0 (metres)")
        if not 0.0 <= self.payload_mass < math.inf:
            raise ConfigError(f"uncertainty.payload_mass = {self.payload_mass!r} is out of range: must be >= 0")
        object.__setattr__(self, "payload_com", _floats("uncertainty.payload_com", self.payload_com, 3))
        object.__setattr__(
            self, "payload_inertia", _floats("uncertainty.payload_inertia", self.payload_inertia, 3, nonneg=True)
        )
        for name in ("mass_scale", "inertia_scale"):
            v = _floats(f"uncertainty.{name}", getattr(self, name))
            if not all(x > 0 for x in v):
                raise ConfigError(f"uncertainty.{name} = {list(v)} is out of range: every factor must be > 0")
            object.__setattr__(self, name, v)
        object.__setattr__(self, "viscous", _floats("uncertainty.viscous", self.viscous, nonneg=True))
        object.__setattr__(self, "coulomb", _floats("uncertainty.coulomb", self.coulomb, nonneg=True))
        object.__setattr__(self, "coulomb_smoothing",
                           _floats("uncertainty.coulomb_smoothing", self.coulomb_smoothing, nonneg=True))

    def _per_link(self, name: str, n: int) -> np.ndarray:
        v = getattr(self, name)
        if len(v) not in (1, n):
            raise ConfigError(f"uncertainty.{name} must hold 1 or {n} values (one per link), got {len(v)}")
        return np.broadcast_to(np.asarray(v), (n,))

    def draw(self, n_links: int) -> Draw:
        """The realisation for ``n_links`` links (identity when nothing is perturbed)."""
        rng = np.random.default_rng(self.seed)
        mass = self._per_link("mass_scale", n_links) * (1.0 + self.mass * rng.uniform(-1.0, 1.0, n_links))
        inertia = self._per_link("inertia_scale", n_links) * (1.0 + self.inertia * rng.uniform(-1.0, 1.0, n_links))
        com = self.com * rng.uniform(-1.0, 1.0, (n_links, 3))
        return Draw(mass, inertia, com)

    def payload(self) -> Inertial | None:
        if self.payload_mass == 0.0:
            return None
        return Inertial(self.payload_mass, np.array(self.payload_com), np.diag(self.payload_inertia))

    def friction(self, n: int) -> Friction:
        def per_joint(name: str, v: tuple[float, ...]) -> tuple[float, ...]:
            if len(v) == 1:
                return v * n
            if len(v) != n:
                raise ConfigError(f"uncertainty.{name} must hold 1 or {n} values (one per joint), got {len(v)}")
            return v

        return Friction(per_joint("viscous", self.viscous), per_joint("coulomb", self.coulomb),
                        per_joint("coulomb_smoothing", self.coulomb_smoothing))

    def true_links(self, links: list[Inertial]) -> list[Inertial]:
        """The nominal links perturbed, then the payload fused with the last link."""
        out = self.draw(len(links)).apply(links)
        if (p := self.payload()) is not None:
            out[-1] = out[-1].fused(p)
        return out
