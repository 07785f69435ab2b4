"""Desired joint trajectories q_d(t) with analytic first and second derivatives.

Every reference has ``n`` joints and ``evaluate(t)`` returning ``(q_d, dq_d, ddq_d)``, each of
shape ``(T, n)`` for a time array ``t`` of shape ``(T,)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ConfigError


def _vec(name: str, x, n: int | None = None) -> np.ndarray:
    if x is None:
        raise ConfigError(f"{name} is required for this reference.kind")
    a = np.atleast_1d(np.asarray(x, dtype=float))
    if a.ndim != 1 or (n is not None and a.size != n):
        raise ConfigError(f"{name} must be a list of {n if n else 'joint'} numbers, got {np.shape(x)}")
    return a


@dataclass(frozen=True, eq=False)
class ExponentialReference:
    """q_d,i(t) = offset_i + sum_k amplitudes[i, k] exp(-rates[k] t)."""

    offset: np.ndarray
    amplitudes: np.ndarray
    rates: np.ndarray

    @property
    def n(self) -> int:
        return self.offset.size

    def evaluate(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        q = np.broadcast_to(self.offset, (t.size, self.n)).copy()
        dq = np.zeros((t.size, self.n))
        ddq = np.zeros((t.size, self.n))
        for k, rate in enumerate(self.rates):  # one exp per rate, shared by the joints
            e = np.exp(-rate * t)[:, None]
            A = self.amplitudes[:, k][None, :]
            q += A * e
            dq -= rate * A * e
            ddq += rate * rate * A * e
        return q, dq, ddq


def paper_reference() -> ExponentialReference:
    """Section 5: q_d1 = 1.45 - 1.4 e^-t + 0.6 e^-4t,  q_d2 = 1.25 + e^-t - 0.5 e^-4t."""
    return ExponentialReference(
        np.array([1.45, 1.25]), np.array([[-1.4, 0.6], [1.0, -0.5]]), np.array([1.0, 4.0])
    )


@dataclass(frozen=True, eq=False)
class ConstantReference:
    value: np.ndarray

    @property
    def n(self) -> int:
        return self.value.size

    def evaluate(self, t):
        T = np.atleast_1d(t).size
        z = np.zeros((T, self.n))
        return np.broadcast_to(self.value, (T, self.n)).copy(), z, z.copy()


@dataclass(frozen=True, eq=False)
class SinusoidReference:
    """q_d,i(t) = offset_i + amplitude_i sin(frequency_i t + phase_i) (frequency in rad/s)."""

    offset: np.ndarray
    amplitude: np.ndarray
    frequency: np.ndarray
    phase: np.ndarray

    @property
    def n(self) -> int:
        return self.offset.size

    def evaluate(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))[:, None]
        arg = self.frequency * t + self.phase
        A, w = self.amplitude, self.frequency
        return self.offset + A * np.sin(arg), A * w * np.cos(arg), -A * w * w * np.sin(arg)


@dataclass(frozen=True, eq=False)
class QuinticReference:
    """Rest-to-rest quintic from ``start`` to ``goal`` over [t0, t0 + duration], held outside."""

    start: np.ndarray
    goal: np.ndarray
    t0: float
    duration: float

    @property
    def n(self) -> int:
        return self.start.size

    def evaluate(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tau = np.clip((t - self.t0) / self.duration, 0.0, 1.0)[:, None]
        inside = ((t >= self.t0) & (t <= self.t0 + self.duration))[:, None]
        d = (self.goal - self.start)[None]
        p = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
        dp = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / self.duration * inside
        ddp = (60 * tau - 180 * tau**2 + 120 * tau**3) / self.duration**2 * inside
        return self.start + d * p, d * dp, d * ddp


def make_reference(kind: str, n: int, **params) -> object:
    """Build a reference from config values (``reference.kind`` and its keys)."""
    if kind == "paper":
        ref = paper_reference()
    elif kind == "constant":
        ref = ConstantReference(_vec("reference.value", params["value"], n))
    elif kind == "sinusoid":
        ref = SinusoidReference(
            _vec("reference.offset", params["offset"], n),
            _vec("reference.amplitude", params["amplitude"], n),
            _vec("reference.frequency", params["frequency"], n),
            _vec("reference.phase", params["phase"], n),
        )
    elif kind == "quintic":
        if not params["duration"] > 0:
            raise ConfigError(f"reference.duration = {params['duration']!r} is out of range: must be > 0")
        ref = QuinticReference(
            _vec("reference.start", params["start"], n),
            _vec("reference.goal", params["goal"], n),
            float(params["t0"]),
            float(params["duration"]),
        )
    else:
        raise ConfigError(f"reference.kind = {kind!r} is not one of ['constant', 'paper', 'quintic', 'sinusoid']")
    if ref.n != n:
        raise ConfigError(f"reference.kind = {kind!r} has {ref.n} joints but the plant has {n}")
    return ref
