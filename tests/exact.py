"""Exact RL integrals and derivatives of the FRACTIONAL.md test signals (zero history).

Power functions are evaluated in closed form on whole arrays; e^{-t} and sin(wt) through
Mittag-Leffler functions with mpmath at a subset of sample indices.
"""

from __future__ import annotations

import functools

import mpmath
import numpy as np
from scipy.special import gamma

SIGNALS = ("one", "t", "t2", "exp", "sin1", "sin10")


def signal(name: str, t: np.ndarray) -> np.ndarray:
    return {
        "one": lambda: np.ones_like(t),
        "t": lambda: t.copy(),
        "t2": lambda: t**2,
        "exp": lambda: np.exp(-t),
        "sin1": lambda: np.sin(t),
        "sin10": lambda: np.sin(10 * t),
    }[name]()


def _ml1(b: float, z: float) -> float:
    return float(mpmath.hyp1f1(1, b, z) / mpmath.gamma(b))


def _ml2(b: float, x: float) -> float:
    # E_{2,b}(-x^2) = 1F2(1; b/2, (b+1)/2; -x^2/4) / Gamma(b)
    return float(mpmath.hyp1f2(1, b / 2, (b + 1) / 2, -(x * x) / 4) / mpmath.gamma(b))


@functools.lru_cache(maxsize=None)
def _ml_values(name: str, kind: str, order: float, ts: tuple[float, ...]) -> np.ndarray:
    out = []
    for t in ts:
        if name == "exp":
            b = 1 + order if kind == "I" else 1 - order
            p = order if kind == "I" else -order
            out.append(t**p * _ml1(b, -t))
        else:
            w = 1.0 if name == "sin1" else 10.0
            b = 2 + order if kind == "I" else 2 - order
            p = 1 + order if kind == "I" else 1 - order
            out.append(w * t**p * _ml2(b, w * t))
    return np.array(out)


def exact(name: str, kind: str, order: float, t: np.ndarray) -> np.ndarray:
    """kind 'I': I^order f; kind 'D': RL D^order f. t must be > 0."""
    a = order
    if name == "one":
        return t**a / gamma(1 + a) if kind == "I" else t ** (-a) / gamma(1 - a)
    if name == "t":
        return t ** (1 + a) / gamma(2 + a) if kind == "I" else t ** (1 - a) / gamma(2 - a)
    if name == "t2":
        return 2 * t ** (2 + a) / gamma(3 + a) if kind == "I" else 2 * t ** (2 - a) / gamma(3 - a)
    return _ml_values(name, kind, order, tuple(float(x) for x in t))


def check_indices(t: np.ndarray, name: str, t_min: float = 0.01, n_ml: int = 120) -> np.ndarray:
    """All samples with t >= t_min for power functions; a log-spaced subset for ML cases."""
    idx = np.nonzero(t >= t_min - 1e-12)[0]
    if name in ("one", "t", "t2"):
        return idx
    pick = np.unique(np.round(np.geomspace(idx[0], idx[-1], n_ml)).astype(int))
    return pick
