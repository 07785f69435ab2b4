"""Frozen gain sets, validated at construction against the ranges the paper's proofs need.

Names follow the paper spelled in ASCII: sigma1..sigma5, alpha1, alpha2, beta, mu1, mu2, mu11,
mu22, gamma1, gamma2, eta1..eta3 (eta-bar in the paper), xi (bounds) and xi0 (initial estimates).
"""

from __future__ import annotations

import math
from dataclasses import astuple, dataclass, fields

import numpy as np

from ..errors import GainError

INF = math.inf


def check_range(name: str, value: float, low: float = -INF, high: float = INF, *, low_closed: bool = False) -> None:
    """Raise GainError unless low < value < high (low <= value if low_closed)."""
    v = float(value)
    ok = (v >= low if low_closed else v > low) and v < high and not math.isnan(v)
    if not ok:
        lo = f"{low} <= {name}" if low_closed else f"{low} < {name}"
        allowed = lo + (f" < {high}" if high != INF else "")
        raise GainError(name, value, allowed)


@dataclass(frozen=True)
class SurfaceGains:
    """Gains of the fractional integral surface (9) and the reaching law (13)-(14)/(26); Table 1 defaults."""

    sigma1: float = 5.0
    sigma2: float = 25.0
    sigma3: float = 1.0
    alpha1: float = 0.9
    alpha2: float = 1.1
    beta: float = 0.99
    mu1: float = 10.0
    mu2: float = 10.0
    mu11: float = 0.9
    mu22: float = 1.01
    sigma4: float = 10.0
    sigma5: float = 100.0
    gamma1: float = 0.5
    gamma2: float = 1.1

    def __post_init__(self) -> None:
        for name in ("sigma1", "sigma2", "sigma3", "sigma4", "sigma5", "mu1", "mu2"):
            check_range(name, getattr(self, name), 0.0)
        check_range("alpha1", self.alpha1, 0.0, 1.0)
        check_range("alpha2", self.alpha2, 1.0)
        check_range("beta", self.beta, 0.0, 1.0)
        check_range("mu11", self.mu11, 0.0, 1.0)
        check_range("mu22", self.mu22, 1.0)
        check_range("gamma1", self.gamma1, 0.0, 1.0)
        check_range("gamma2", self.gamma2, 1.0)

    def packed(self) -> np.ndarray:
        return np.array(astuple(self), dtype=float)


SURFACE_FIELDS = tuple(f.name for f in fields(SurfaceGains))


@dataclass(frozen=True)
class AblationGains:
    """R-A (SPEC 7.2): the surface without integral and super-linear terms (sigma1 = sigma2 = mu2 = 0, gamma2 = 1)."""

    sigma3: float = 1.0
    beta: float = 0.99
    mu1: float = 10.0
    mu11: float = 0.9
    sigma4: float = 10.0
    sigma5: float = 100.0
    gamma1: float = 0.5

    def __post_init__(self) -> None:
        for name in ("sigma3", "sigma4", "mu1"):
            check_range(name, getattr(self, name), 0.0)
        check_range("sigma5", self.sigma5, 0.0, low_closed=True)
        check_range("beta", self.beta, 0.0, 1.0)
        check_range("mu11", self.mu11, 0.0, 1.0)
        check_range("gamma1", self.gamma1, 0.0, 1.0)

    def packed(self) -> np.ndarray:
        """In the SurfaceGains layout, with the removed terms set to zero."""
        return np.array(
            [0.0, 0.0, self.sigma3, 0.5, 2.0, self.beta, self.mu1, 0.0, self.mu11, 2.0,
             self.sigma4, self.sigma5, self.gamma1, 1.0]
        )


@dataclass(frozen=True)
class AFTFOSMCGains:
    """R-B (SPEC 7.1): s = e1' + lam I^{1-alpha}[e1^[gamma]], reaching k2 s^[rho] + k1 s.

    Defaults map the proposed method's gains: lam = mu1, gamma = mu11, alpha = beta, k2 = sigma4,
    rho = gamma1, k1 = sigma5 (exponent 1: finite-time, not fixed-time).
    """

    lam: float = 10.0
    gamma: float = 0.9
    alpha: float = 0.99
    k1: float = 100.0
    k2: float = 10.0
    rho: float = 0.5

    def __post_init__(self) -> None:
        check_range("lambda (mu1)", self.lam, 0.0)
        check_range("gamma (mu11)", self.gamma, 0.0, 1.0)
        check_range("alpha (beta)", self.alpha, 0.0, 1.0)
        check_range("k1 (sigma5)", self.k1, 0.0, low_closed=True)
        check_range("k2 (sigma4)", self.k2, 0.0)
        check_range("rho (gamma1)", self.rho, 0.0, 1.0)

    def packed(self) -> np.ndarray:
        return np.array([self.lam, self.gamma, self.alpha, self.k2, self.rho, self.k1])


@dataclass(frozen=True)
class Adaptation:
    """Adaptive law (27): xi_hat' = eta * (||s||, ||s|| ||q||, ||s|| ||dq||^2), xi_hat(0) = xi0."""

    eta1: float = 0.1
    eta2: float = 0.1
    eta3: float = 0.1
    xi0: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("eta1", "eta2", "eta3"):
            check_range(name, getattr(self, name), 0.0)
        if len(self.xi0) != 3:
            raise GainError("xi0", self.xi0, "three values >= 0")
        for i, v in enumerate(self.xi0):
            check_range(f"xi0[{i}]", v, 0.0, low_closed=True)

    def rates(self) -> np.ndarray:
        return np.array([self.eta1, self.eta2, self.eta3])


@dataclass(frozen=True)
class KnownBounds:
    """Bound (8) on the lumped uncertainty, ||U|| <= xi1 + xi2 ||q|| + xi3 ||dq||^2, for FoIFxTSM.

    Not printed in the paper; the defaults are an assumption sized for the Section 5 scenario.
    """

    xi1: float = 1.0
    xi2: float = 0.1
    xi3: float = 0.1

    def __post_init__(self) -> None:
        for name in ("xi1", "xi2", "xi3"):
            check_range(name, getattr(self, name), 0.0, low_closed=True)

    def values(self) -> np.ndarray:
        return np.array([self.xi1, self.xi2, self.xi3])
