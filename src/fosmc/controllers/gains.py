"""Range checks shared by the gain dataclasses, and the adaptive law (27) used by several laws.

Names follow the paper spelled in ASCII: sigma1..sigma5, alpha1, alpha2, beta, mu1, mu2, mu11,
mu22, gamma1, gamma2, eta1..eta3 (eta-bar in the paper), xi (bounds) and xi0 (initial estimates).
Each law's own gains live in its module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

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
