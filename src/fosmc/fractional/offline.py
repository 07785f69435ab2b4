"""Offline fractional integral and derivative of whole sampled signals.

``integral(x, alpha, dt)`` and ``derivative(x, beta, dt)`` take ``x`` of shape ``(T,)`` or
``(T, n)`` sampled at ``t_k = k dt`` (time-major) with zero history before ``t = 0``, and return
an array of the same shape. ``soe``, ``gl`` and ``oustaloup`` run the streaming kernel over the
array (so streaming and offline agree bit for bit); ``gl-direct`` and ``pi-direct`` evaluate the
full-memory sums as one zero-padded FFT convolution; ``gl-window`` (with ``memory``, its window in
s) runs its streaming kernel.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import cumulative_trapezoid
from scipy.signal import fftconvolve
from scipy.special import gamma

from ..errors import OptionError, ShapeError
from .operator import METHODS, check_order, check_step, design, pi_weights
from .soe_design import gl_weights

__all__ = ["integral", "derivative"]

_GL_FAMILY = {"gl", "gl-direct", "gl-window"}


def _as_signal(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim not in (1, 2) or x.shape[0] < 1:
        raise ShapeError(f"x must have shape (T,) or (T, n) with T >= 1, got {x.shape}")
    return x


def _conv(w: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Causal linear convolution sum_k w[k] x[n-k], first len(x) samples."""
    if x2.shape[0] == 0:
        return np.zeros_like(x2)
    return fftconvolve(w[: x2.shape[0], None], x2, axes=0)[: x2.shape[0]]


def _direct(method: str, b: float, dt: float, x2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    T = x2.shape[0]
    if method == "gl-direct":
        out_i = dt ** (1 - b) * _conv(gl_weights(b - 1.0, T), x2)
        out_d = dt ** (-b) * _conv(gl_weights(b, T), x2)
        return out_i, out_d
    A, a0, L = pi_weights(b, T)
    f0 = x2[0]
    a = 1.0 - b
    out_i = np.zeros_like(x2)
    out_d = np.empty_like(x2)
    out_d[0] = dt ** (-b) * f0
    if T > 1:
        n = np.arange(1, T, dtype=float)[:, None]
        out_i[1:] = dt**a / gamma(a + 2) * (a0[1:, None] * f0 + _conv(A, x2[1:]))
        start = f0 * (n * dt) ** (-b) / gamma(1 - b)
        out_d[1:] = start + dt ** (-b) / gamma(2 - b) * _conv(L, np.diff(x2, axis=0))
    return out_i, out_d


def _pair(x: np.ndarray, b: float, dt: float, method: str, tolerance: float,
          memory: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    x2 = np.ascontiguousarray(x.reshape(x.shape[0], -1))
    if method in ("gl-direct", "pi-direct"):
        out_i, out_d = _direct(method, b, dt, x2)
    else:
        op = design(b, dt, max(x2.shape[0] - 1, 1) * dt, method=method, tolerance=tolerance, memory=memory)
        out_i, out_d = op.apply(x2)
    return out_i.reshape(x.shape), out_d.reshape(x.shape)


def _check_method(method: str) -> None:
    if method not in METHODS:
        raise OptionError("method", method, f"one of {sorted(METHODS)}")


def integral(x: np.ndarray, alpha: float, dt: float, *, method: str = "soe", tolerance: float = 1e-8,
             memory: float | None = None) -> np.ndarray:
    """RL fractional integral I^alpha x (alpha >= 0; alpha = 0 is the identity).

    Orders above 1 are composed as I^alpha = I^m I^(alpha - m) with m = floor(alpha); the
    integer part is the cumulative trapezoid rule (rectangle rule for the GL family, which makes
    the composition exact for GL weights).
    """
    _check_method(method)
    x = _as_signal(x)
    dt = check_step(dt)
    alpha = float(alpha)
    if math.isnan(alpha) or alpha < 0.0:
        raise OptionError("alpha", alpha, "alpha >= 0", reason="is out of range: must satisfy alpha >= 0")
    m = math.floor(alpha)
    frac = alpha - m
    y = x.copy()
    if frac > 1e-14:
        y = _pair(y, 1.0 - frac, dt, method, tolerance, memory)[0]
    for _ in range(m):
        if method in _GL_FAMILY:
            y = dt * np.cumsum(y, axis=0)
        else:
            y = cumulative_trapezoid(y, dx=dt, axis=0, initial=0.0)
    return y


def derivative(
    x: np.ndarray, beta: float, dt: float, *, method: str = "soe", caputo: bool = False, tolerance: float = 1e-8,
    memory: float | None = None,
) -> np.ndarray:
    """RL fractional derivative D^beta x, 0 <= beta < 1 (beta = 0 is the identity).

    ``caputo=True`` returns the Caputo derivative, i.e. the RL derivative of ``x - x[0]``. It
    drops the start term ``x[0] t^-beta / Gamma(1-beta)`` and so no longer equals d/dt of the
    RL integral I^{1-beta} x when x[0] != 0.
    """
    _check_method(method)
    x = _as_signal(x)
    dt = check_step(dt)
    if float(beta) == 0.0:
        return x.copy()
    b = check_order("beta", beta, low=0.0, high=1.0)
    if caputo:
        x = x - x[0]
    return _pair(x, b, dt, method, tolerance, memory)[1]
