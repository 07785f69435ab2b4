"""Oustaloup's recursive approximation of s^gamma, discretised section by section (Tustin)."""

from __future__ import annotations

import numpy as np


def oustaloup_zpk(gamma_: float, w_low: float, w_high: float, order: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Zeros, poles (as positive corner frequencies) and gain of the 2N+1 section filter.

    G(s) = gain * prod_k (s + zeros[k]) / (s + poles[k]), fitted to s^gamma on [w_low, w_high].
    """
    k = np.arange(-order, order + 1)
    span = w_high / w_low
    n_sec = 2 * order + 1
    zeros = w_low * span ** ((k + order + 0.5 * (1.0 - gamma_)) / n_sec)
    poles = w_low * span ** ((k + order + 0.5 * (1.0 + gamma_)) / n_sec)
    return zeros, poles, w_high**gamma_


def tustin_sections(zeros: np.ndarray, poles: np.ndarray, h: float) -> np.ndarray:
    """(a, b0, b1) per section for y_n = a y_{n-1} + b0 u_n + b1 u_{n-1}."""
    c = 2.0 / h
    den = c + poles
    return np.column_stack(((c - poles) / den, (c + zeros) / den, (zeros - c) / den)).ravel()
