"""Sum-of-exponentials (SOE) designs for the fractional kernels.

Two completely monotone objects are approximated by sums of decaying exponentials:

* the RL kernel ``k(t) = t^{-b} / Gamma(1-b)`` on ``[h, T]`` (``soe`` method), from
  ``k(t) = (sin(pi b)/pi) * integral_0^inf s^(b-1) exp(-s t) ds``;
* the Grunwald-Letnikov integral weights ``omega_k = Gamma(k+a)/(Gamma(a) k!)``, ``a = 1-b``,
  on ``k = 1..N`` (``gl`` method), from the Hausdorff representation
  ``omega_k = (sin(pi a)/pi) * integral_0^inf exp(-u k) exp(-u a) (1-exp(-u))^(-a) du``.

Both integrals are discretised with the trapezoid rule in ``x`` under McLean's substitution
``s = sigma * exp(x - exp(-x))`` with ``sigma`` the reciprocal horizon, then the end nodes are
trimmed while the maximum relative error on a log grid stays below the tolerance. The step
``dx`` starts at ``0.9 pi^2 / ln(1/eps)`` and shrinks until the tolerance is met.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from ..errors import OptionError
from ..special import gamma

__all__ = ["KernelSOE", "GLWeightsSOE", "kernel_soe", "gl_weights_soe", "gl_weights"]


@dataclass(frozen=True)
class KernelSOE:
    """k(t) = t^{-b}/Gamma(1-b) ~ sum_j weights[j] exp(-nodes[j] t) on [h, T]."""

    b: float
    h: float
    horizon: float
    tolerance: float
    nodes: np.ndarray
    weights: np.ndarray
    max_rel_error: float


@dataclass(frozen=True)
class GLWeightsSOE:
    """omega_k ~ sum_j coeffs[j] ratios[j]**k for k = 1..n_max (GL weights of order -(1-b))."""

    b: float
    n_max: int
    tolerance: float
    ratios: np.ndarray
    coeffs: np.ndarray
    max_rel_error: float


def _log_grid(lo: float, hi: float, per_decade: int = 60) -> np.ndarray:
    decades = max(math.log10(hi / lo), 1e-9)
    return np.logspace(math.log10(lo), math.log10(hi), int(per_decade * decades) + 2)


def _trim(basis: np.ndarray, quad: np.ndarray, exact: np.ndarray, tol: float) -> tuple[int, int, float]:
    """Drop end nodes while the relative error of basis @ quad stays <= tol."""
    lo, hi = 0, quad.size

    def err(a: int, b: int) -> float:
        return float(np.max(np.abs(basis[:, a:b] @ quad[a:b] - exact) / exact))

    e = err(lo, hi)
    if e > tol:
        return lo, hi, e
    while hi - lo > 1 and (e2 := err(lo + 1, hi)) <= tol:
        lo, e = lo + 1, e2
    while hi - lo > 1 and (e2 := err(lo, hi - 1)) <= tol:
        hi, e = hi - 1, e2
    return lo, hi, e


def _x_lo(p: float, tol: float) -> float:
    """Left end of the x range: the small-s tail behaves like s^p, so it is cut where s^p < tol."""
    return -math.log(math.log(1.0 / tol) / p + 10.0) - 1.0


def _mclean(sigma: float, dx: float, x_lo: float, x_hi: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nodes s, log(s) and the Jacobian factor dx (1 + e^-x), so that ds = s * jac."""
    x = dx * np.arange(math.floor(x_lo / dx), math.ceil(x_hi / dx) + 1)
    log_s = math.log(sigma) + x - np.exp(-x)
    return np.exp(log_s), log_s, (1.0 + np.exp(-x)) * dx


def _fit(points: np.ndarray, exact: np.ndarray, quad_for, sigma: float, x_hi: float, b: float,
         tolerance: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Trapezoid nodes and weights under McLean's substitution, dx shrunk until ``tolerance`` holds.

    ``quad_for(nodes, log_nodes, jac)`` returns the quadrature weights of the integrand.
    """
    factor = 0.9
    while True:
        dx = factor * math.pi**2 / math.log(1.0 / tolerance)
        nodes, log_nodes, jac = _mclean(sigma, dx, _x_lo(b, tolerance), x_hi)
        quad = quad_for(nodes, log_nodes, jac)
        lo, hi, err = _trim(np.exp(-np.outer(points, nodes)), quad, exact, tolerance)
        if err <= tolerance or factor < 0.3:
            break
        factor -= 0.05
    if err > tolerance:
        raise OptionError("tolerance", tolerance, "", reason=f"is not reached by the SOE design (got {err:.2e})")
    return nodes[lo:hi].copy(), quad[lo:hi].copy(), err


def kernel_soe(b: float, h: float, horizon: float, tolerance: float = 1e-8) -> KernelSOE:
    """Design the SOE of t^{-b}/Gamma(1-b) on [h, horizon] to a relative tolerance."""
    if not 0.0 < b < 1.0:
        raise OptionError("b", b, "0 < b < 1", reason="(the kernel exponent) is out of range: must satisfy 0 < b < 1")
    horizon = max(horizon, 2.0 * h)
    t = _log_grid(h, horizon)
    exact = t ** (-b) / gamma(1.0 - b)
    sigma = 1.0 / horizon
    s_max = (math.log(1.0 / tolerance) + 10.0) / h
    # s^(b-1) ds = s^b jac, evaluated in logs because s underflows for small b
    weights = lambda s, log_s, jac: math.sin(math.pi * b) / math.pi * np.exp(b * log_s) * jac  # noqa: E731
    nodes, quad, err = _fit(t, exact, weights, sigma, math.log(s_max / sigma) + 1.0, b, tolerance)
    return KernelSOE(b, h, horizon, tolerance, nodes, quad, err)


def gl_weights(order: float, n: int) -> np.ndarray:
    """Grunwald-Letnikov weights omega_k = (-1)^k binom(order, k), k = 0..n-1.

    ``order > 0`` gives a derivative, ``order < 0`` an integral of order ``-order``.
    """
    k = np.arange(1, n, dtype=float)
    w = np.empty(n)
    w[0] = 1.0
    w[1:] = np.cumprod(1.0 - (order + 1.0) / k)
    return w


def gl_weights_soe(b: float, n_max: int, tolerance: float = 1e-8) -> GLWeightsSOE:
    """Design the SOE of the GL integral weights of order a = 1-b for k = 1..n_max."""
    if not 0.0 < b < 1.0:
        raise OptionError("b", b, "0 < b < 1", reason="(the kernel exponent) is out of range: must satisfy 0 < b < 1")
    a = 1.0 - b
    n_max = max(int(n_max), 2)
    k = np.unique(np.round(np.logspace(0.0, math.log10(n_max), 400))).astype(np.int64)
    exact = gl_weights(-a, n_max + 1)[k]
    sigma = 1.0 / n_max
    u_max = math.log(1.0 / tolerance) + 10.0

    def weights(u, log_u, jac):
        # (1 - e^-u)^(-a) du = exp(log u - a log(1 - e^-u)) jac, in logs for tiny u
        log_1m = np.where(u < 1e-12, log_u, np.log(-np.expm1(-np.maximum(u, 1e-300))))
        return math.sin(math.pi * a) / math.pi * np.exp(-u * a + log_u - a * log_1m) * jac

    u, quad, err = _fit(k.astype(float), exact, weights, sigma, math.log(u_max / sigma) + 1.0, b, tolerance)
    return GLWeightsSOE(b, n_max, tolerance, np.exp(-u), quad, err)
