"""The signed power ``x^[a] = |x|^a sign(x)`` (element-wise) and the switching functions.

These are the only definitions of the paper's ``x^y`` notation in fosmc; every controller
imports them from here. ``sign(0) = 0`` everywhere.
"""

from __future__ import annotations

import numpy as np
from ._jit import kernel

@kernel(inline=True)
def sig(x: float, a: float) -> float:
    """Signed power |x|^a sign(x) of a scalar; 0 at x = 0."""
    if x > 0.0:
        return x**a
    if x < 0.0:
        return -((-x) ** a)
    return 0.0


@kernel(inline=True)
def sig_pair(x: float, a: float, b: float) -> tuple[float, float]:
    """(x^[a], x^[b]) from one logarithm: the reaching and surface terms use two powers of one signal."""
    if x == 0.0:
        return 0.0, 0.0
    ax = abs(x)
    la = np.log(ax)
    pa = np.exp(a * la)
    pb = np.exp(b * la)
    if x < 0.0:
        return -pa, -pb
    return pa, pb


@kernel(inline=True)
def abs_pow_times(x: float, a: float, v: float) -> float:
    """|x|^a * v with the paper's rule that the product is 0 at x = 0 (used for a < 0)."""
    if x == 0.0:
        return 0.0
    return abs(x) ** a * v


@kernel(inline=True)
def switch(s: float, code: int, width: float) -> float:
    """Switching function by code (the index in ``fosmc.controllers.options.SWITCHING``):
    0 sign(s), 1 sat(s/width), 2 tanh(s/width)."""
    if code == 0:
        if s > 0.0:
            return 1.0
        if s < 0.0:
            return -1.0
        return 0.0
    if code == 1:
        r = s / width
        if r > 1.0:
            return 1.0
        if r < -1.0:
            return -1.0
        return r
    return np.tanh(s / width)


def sig_array(x: np.ndarray, a: float) -> np.ndarray:
    """Vectorised signed power for analysis and plotting code."""
    x = np.asarray(x, dtype=float)
    return np.abs(x) ** a * np.sign(x)
