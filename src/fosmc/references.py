"""Desired joint trajectories q_d(t) with analytic first and second derivatives.

Every reference has ``n`` joints and ``evaluate(t)`` returning ``(q_d, dq_d, ddq_d)``, each of
shape ``(T, n)`` for a time array ``t`` of shape ``(T,)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ._jit import kernel

from .errors import ConfigError

EXPONENTIAL, CONSTANT, SINUSOID, QUINTIC = 0, 1, 2, 3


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

    def packed(self) -> tuple[int, np.ndarray]:
        m = self.rates.size
        return EXPONENTIAL, np.concatenate([[self.n, m], self.offset, self.amplitudes.ravel(), self.rates])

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

    def packed(self) -> tuple[int, np.ndarray]:
        return CONSTANT, np.concatenate([[self.n], self.value])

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

    def packed(self) -> tuple[int, np.ndarray]:
        return SINUSOID, np.concatenate([[self.n], self.offset, self.amplitude, self.frequency, self.phase])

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

    def packed(self) -> tuple[int, np.ndarray]:
        return QUINTIC, np.concatenate([[self.n, self.t0, self.duration], self.start, self.goal])

    def evaluate(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tau = np.clip((t - self.t0) / self.duration, 0.0, 1.0)[:, None]
        inside = ((t >= self.t0) & (t <= self.t0 + self.duration))[:, None]
        d = (self.goal - self.start)[None]
        p = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
        dp = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / self.duration * inside
        ddp = (60 * tau - 180 * tau**2 + 120 * tau**3) / self.duration**2 * inside
        return self.start + d * p, d * dp, d * ddp


PRECOMPUTED = -1  # for the loops: a reference without a compiled form, sampled beforehand


@kernel(inline=True)
def reference_eval(kind, rp, t, qd, dqd, ddqd):
    """Compiled q_d, q_d', q_d'' at one time t for a reference packed by ``packed()``."""
    n = int(rp[0])
    if kind == EXPONENTIAL:
        m = int(rp[1])
        off, amp, rates = 2, 2 + n, 2 + n + n * m
        for i in range(n):
            qd[i] = rp[off + i]
            dqd[i] = 0.0
            ddqd[i] = 0.0
        for k in range(m):
            r = rp[rates + k]
            e = np.exp(-r * t)
            for i in range(n):
                a = rp[amp + i * m + k] * e
                qd[i] += a
                dqd[i] -= r * a
                ddqd[i] += r * r * a
    elif kind == CONSTANT:
        for i in range(n):
            qd[i] = rp[1 + i]
            dqd[i] = 0.0
            ddqd[i] = 0.0
    elif kind == SINUSOID:
        for i in range(n):
            A, w = rp[1 + n + i], rp[1 + 2 * n + i]
            arg = w * t + rp[1 + 3 * n + i]
            sn, cs = np.sin(arg), np.cos(arg)
            qd[i] = rp[1 + i] + A * sn
            dqd[i] = A * w * cs
            ddqd[i] = -A * w * w * sn
    else:
        t0, dur = rp[1], rp[2]
        tau = min(max((t - t0) / dur, 0.0), 1.0)
        inside = 1.0 if t0 <= t <= t0 + dur else 0.0
        p = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
        dp = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / dur * inside
        ddp = (60 * tau - 180 * tau**2 + 120 * tau**3) / dur**2 * inside
        for i in range(n):
            d = rp[3 + n + i] - rp[3 + i]
            qd[i] = rp[3 + i] + d * p
            dqd[i] = d * dp
            ddqd[i] = d * ddp


@kernel
def _sample_compiled(kind, rp, t, qd, dqd, ddqd):
    for k in range(t.shape[0]):
        reference_eval(kind, rp, t[k], qd[k], dqd[k], ddqd[k])


def sample(reference, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q_d, q_d', q_d'' on the grid t, through the compiled evaluator where the reference has one,
    so that every engine (and the real-time controller) sees bit-identical reference samples."""
    if not hasattr(reference, "packed"):
        return tuple(np.ascontiguousarray(a) for a in reference.evaluate(t))
    kind, rp = reference.packed()
    out = np.empty((3, t.size, reference.n))
    _sample_compiled(kind, rp, np.ascontiguousarray(t, dtype=float), out[0], out[1], out[2])
    return out[0], out[1], out[2]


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
