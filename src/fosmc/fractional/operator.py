"""Frozen designs of the streaming RL operator pair and their explicit state.

A [`FractionalOperator`][fosmc.fractional.operator.FractionalOperator] computes, sample by sample and for any number
of channels,

* ``I = I^{1-beta} f`` (the RL integral of order ``1 - beta``; the paper's ``D^{beta-1}``), and
* ``D = D^beta f`` (the RL derivative of order ``beta``),

from one history with zero values before ``t = 0``. The design is immutable; the state is a
plain ``(channels, state_size)`` array the caller owns, so runs can be copied, reset and
restored.

Methods (``method=``):

``soe`` (default)
    Product integration: ``I`` is the exact RL integral, and ``D`` the exact RL derivative,
    of the piecewise-linear interpolant of the samples (trapezoid rule for ``I``; L1 scheme
    plus the exact start term ``f_0 t^{-beta}/Gamma(1-beta)`` for ``D``). The history part
    of the kernel is a sum of K exponentials (relative error ``tolerance`` on ``[h, T]``).
    ``D = dI/dt`` holds exactly for the interpolant. Errors: ``I`` O(h^2), ``D`` O(h^(2-beta)).
``gl``
    Grunwald-Letnikov with the weight tail as K exponentials. ``D_n = (I_n - I_{n-1})/h``
    holds exactly. Error O(h).
``gl-direct``, ``pi-direct``
    Full-memory references (O(n) work per step) of ``gl`` and ``soe``.
``gl-window``
    Short memory: ``gl-direct`` over the last N = round(memory / h) samples, the current one
    included (``D_n = h^{-beta} sum_{j<N} w_j f_{n-j}``, ``I`` likewise with the weights of
    order ``beta - 1``); O(N) work and memory per step whatever the run's length. A window at
    least as long as the run is ``gl-direct`` bit for bit.
``oustaloup``
    Oustaloup filters (default N = 5 on [1e-3, 1e3] rad/s) for ``s^(beta-1)`` and ``s^beta``,
    Tustin-discretised. A band-limited fit: its error does not fall with h.

Step 0: ``D_0 = h^{-beta} f_0`` for every method except ``oustaloup`` (whose ``D_0`` is the
filter's feedthrough); ``I_0 = 0`` for ``soe``/``pi-direct`` and ``h^{1-beta} f_0`` for
``gl``/``gl-direct``/``gl-window``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from ..errors import OptionError, ShapeError
from ..special import gamma

from . import kernels
from .methods import METHODS, check_window  # noqa: F401  (check_window: re-exported)
from .oustaloup import oustaloup_zpk, tustin_sections
from .soe_design import gl_weights, gl_weights_soe, kernel_soe


def check_order(name: str, value: float, *, low: float, high: float | None) -> float:
    """Validate an operator order: low < value (< high); raise OptionError naming ``name``."""
    value = float(value)
    if math.isnan(value) or value <= low or (high is not None and value >= high):
        rng = f"{low} < {name}" + (f" < {high}" if high is not None else "")
        raise OptionError(name, value, rng, reason=f"is out of range: must satisfy {rng}")
    return value


def check_step(dt: float) -> float:
    dt = float(dt)
    if not (dt > 0.0 and math.isfinite(dt)):
        raise OptionError("dt", dt, "a finite number > 0")
    return dt


@dataclass(frozen=True, eq=False)
class FractionalOperator:
    """Immutable design of the (I^{1-beta}, D^beta) pair; see the module docstring."""

    method: str
    beta: float
    dt: float
    horizon: float
    code: int
    params: np.ndarray
    state_size: int
    n_modes: int
    tolerance: float
    memory: float | None = None  # gl-window: the window (s)

    def init_state(self, n_channels: int = 1) -> np.ndarray:
        """Zero history (all signals 0 before t = 0) for ``n_channels`` channels."""
        return np.zeros((int(n_channels), self.state_size))

    def step(self, state: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Consume one sample ``x`` (shape ``(channels,)``); return ``(I, D)``; updates ``state``."""
        x = np.ascontiguousarray(x, dtype=float).reshape(-1)
        if state.shape != (x.size, self.state_size):  # the compiled kernels do no bounds checks
            raise ShapeError(f"state must have shape ({x.size}, {self.state_size}) for {x.size} channels, "
                             f"got {state.shape}; create it with init_state({x.size})")
        out_i = np.empty_like(x)
        out_d = np.empty_like(x)
        kernels.frac_step(self.code, self.params, state, x, out_i, out_d)
        return out_i, out_d

    def integral_weight(self) -> float:
        """The weight of the newest sample in ``I`` from the second sample on: every method is
        affine in that sample, ``I_n = integral_weight() * f_n + (history)``, which is what an
        implicit law solves for (for ``soe`` it is h^(1-beta)/Gamma(3-beta)). Measured by
        stepping copies of one state with two inputs, so it holds for every method."""
        state = self.init_state(1)
        self.step(state, np.zeros(1))
        zero, one = state.copy(), state.copy()
        return float(self.step(one, np.ones(1))[0][0] - self.step(zero, np.zeros(1))[0][0])

    def apply(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Offline: run the streaming kernel over ``x`` of shape ``(T,)`` or ``(T, n)``."""
        x = np.asarray(x, dtype=float)
        xs = np.ascontiguousarray(x.reshape(x.shape[0], -1))
        out_i = np.empty_like(xs)
        out_d = np.empty_like(xs)
        kernels.frac_apply(self.code, self.params, self.init_state(xs.shape[1]), xs, out_i, out_d)
        return out_i.reshape(x.shape), out_d.reshape(x.shape)


def _phi(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """g0(x) = (1-e^-x)/x and g1(x) = sum (-x)^m/(m+2)!, stable for small x."""
    g0 = np.empty_like(x)
    g1 = np.empty_like(x)
    small = x < 0.1
    xs = x[small]
    term0 = np.ones_like(xs)
    term1 = np.full_like(xs, 0.5)
    s0, s1 = term0.copy(), term1.copy()
    for m in range(1, 14):
        term0 = term0 * (-xs) / (m + 1)
        term1 = term1 * (-xs) / (m + 2)
        s0 += term0
        s1 += term1
    g0[small], g1[small] = s0, s1
    xl = x[~small]
    em = -np.expm1(-xl)
    g0[~small] = em / xl
    g1[~small] = em / xl - (em - xl * np.exp(-xl)) / xl**2
    return g0, g1


def _soe_params(b: float, h: float, horizon: float, tol: float) -> tuple[np.ndarray, int, int]:
    des = kernel_soe(b, h, horizon, tol)
    s, w = des.nodes, des.weights
    K = s.size
    E = np.exp(-s * h)
    g0, g1 = _phi(s * h)
    header = [
        b,
        h,
        K,
        h ** (1 - b) / gamma(2 - b),
        h ** (1 - b) * (1 - b) / gamma(3 - b),
        h ** (-b) / gamma(2 - b),
        1.0 / gamma(1 - b),
        h ** (-b),
    ]
    p = np.concatenate([header, w, E, E * h * g0, E * h * g1])
    return p, kernels.SOE_STATE_HEADER + 2 * K, K


def _gl_params(b: float, h: float, horizon: float, tol: float) -> tuple[np.ndarray, int, int]:
    des = gl_weights_soe(b, int(math.ceil(horizon / h)) + 1, tol)
    K = des.ratios.size
    p = np.concatenate([[b, h, K, h ** (1 - b), des.coeffs.sum()], des.coeffs, des.ratios])
    return p, 1 + K, K


def _n_direct(h: float, horizon: float) -> int:
    return int(math.ceil(horizon / h * (1 + 1e-12))) + 1


def _gl_direct_params(b: float, h: float, horizon: float, tol: float) -> tuple[np.ndarray, int, int]:
    return _gl_window_params(b, h, _n_direct(h, horizon))  # the same layout: a window as long as the run


def pi_weights(b: float, N: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Product-trapezoid weights A (Toeplitz), a0 (first sample) and L1 weights (unscaled).

    I_n = h^a/Gamma(a+2) [a0[n] f_0 + sum_{j=1}^n A[n-j] f_j],  a = 1 - b;
    D_n = f_0 t_n^{-b}/Gamma(1-b) + sum_{j=1}^n (f_j - f_{j-1}) L[n-j] h^{-b}/Gamma(2-b).
    """
    a = 1.0 - b
    m = np.arange(N, dtype=float)
    A = np.empty(N)
    A[0] = 1.0
    A[1:] = (m[1:] + 1) ** (a + 1) - 2 * m[1:] ** (a + 1) + (m[1:] - 1) ** (a + 1)
    a0 = np.zeros(N)
    a0[1:] = (m[1:] - 1) ** (a + 1) - (m[1:] - 1 - a) * m[1:] ** a
    L = (m + 1) ** (1 - b) - m ** (1 - b)
    return A, a0, L


def window_samples(memory: float, h: float) -> int:
    """N = round(memory / h) samples (at least 1) of a gl-window operator."""
    return max(int(round(memory / h)), 1)


def _gl_window_params(b: float, h: float, N: int) -> tuple[np.ndarray, int, int]:
    p = np.concatenate([[b, h, N, h ** (1 - b), h ** (-b), 0.0], gl_weights(b - 1.0, N), gl_weights(b, N)])
    return p, 1 + N, 0


def _pi_direct_params(b: float, h: float, horizon: float, tol: float) -> tuple[np.ndarray, int, int]:
    N = _n_direct(h, horizon)
    A, a0, L = pi_weights(b, N)
    a = 1.0 - b
    header = [b, h, N, h**a / gamma(a + 2), 1.0 / gamma(1 - b), h ** (-b)]
    p = np.concatenate([header, A, a0, L * h ** (-b) / gamma(2 - b)])
    return p, 1 + N, 0


OUSTALOUP_BAND = (1e-3, 1e3)
OUSTALOUP_ORDER = 5


def _oustaloup_params(b: float, h: float, horizon: float, tol: float) -> tuple[np.ndarray, int, int]:
    lo, hi = OUSTALOUP_BAND
    zi, pi_, gi = oustaloup_zpk(b - 1.0, lo, hi, OUSTALOUP_ORDER)
    zd, pd, gd = oustaloup_zpk(b, lo, hi, OUSTALOUP_ORDER)
    S = zi.size
    p = np.concatenate([[b, h, S, gi, gd], tustin_sections(zi, pi_, h), tustin_sections(zd, pd, h)])
    return p, 4 * S, S


_BUILDERS = {
    "soe": _soe_params,
    "gl": _gl_params,
    "gl-direct": _gl_direct_params,
    "pi-direct": _pi_direct_params,
    "oustaloup": _oustaloup_params,
}


@functools.lru_cache(maxsize=64)
def _cached(method: str, beta: float, dt: float, horizon: float, tolerance: float,
            memory: float | None) -> FractionalOperator:
    if method == "gl-window":
        p, size, K = _gl_window_params(beta, dt, window_samples(memory, dt))
    else:
        p, size, K = _BUILDERS[method](beta, dt, horizon, tolerance)
    p.setflags(write=False)
    return FractionalOperator(method, beta, dt, horizon, METHODS[method], p, size, K, tolerance, memory)


def design(
    beta: float, dt: float, horizon: float, *, method: str = "soe", tolerance: float = 1e-8,
    memory: float | None = None,
) -> FractionalOperator:
    """Design the (I^{1-beta}, D^beta) pair for step ``dt`` and runs up to ``horizon`` seconds
    (``memory``: the window of ``gl-window``, s).

    Designs are cached per (method, beta, dt, horizon, tolerance, memory).
    """
    if method not in METHODS:
        raise OptionError("method", method, f"one of {sorted(METHODS)}")
    memory = check_window(method, memory, "memory")
    beta = check_order("beta", beta, low=0.0, high=1.0)
    dt = check_step(dt)
    horizon = float(horizon)
    if not (horizon > 0 and math.isfinite(horizon)):
        raise OptionError("horizon", horizon, "a finite number > 0")
    tolerance = check_order("tolerance", tolerance, low=0.0, high=1e-2)
    return _cached(method, beta, dt, max(horizon, 2 * dt), tolerance, memory)
