"""External torque disturbances tau_d(t): sums of sinusoids plus a constant, per joint.

tau_d,i(t) = offset_i + sum_k amplitudes[i, k] sin(frequencies[i, k] t + phases[i, k]).
``evaluate(t)`` returns shape ``(T, n)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ConfigError


@dataclass(frozen=True, eq=False)
class SinusoidalDisturbance:
    offset: np.ndarray
    amplitudes: np.ndarray
    frequencies: np.ndarray
    phases: np.ndarray

    @property
    def n(self) -> int:
        return self.offset.size

    def evaluate(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.broadcast_to(self.offset, (t.size, self.n)).copy()
        for i in range(self.n):
            for k in range(self.amplitudes.shape[1]):
                if self.amplitudes[i, k] != 0.0:
                    out[:, i] += self.amplitudes[i, k] * np.sin(self.frequencies[i, k] * t + self.phases[i, k])
        return out


def paper_disturbance() -> SinusoidalDisturbance:
    """Section 5: tau_d = [0.2 sin t + 0.5 sin 10t, 0.2 cos 2t + 0.5 sin 10t] N m."""
    return SinusoidalDisturbance(
        np.zeros(2),
        np.array([[0.2, 0.5], [0.2, 0.5]]),
        np.array([[1.0, 10.0], [2.0, 10.0]]),
        np.array([[0.0, 0.0], [np.pi / 2, 0.0]]),
    )


def zero_disturbance(n: int) -> SinusoidalDisturbance:
    z = np.zeros((n, 1))
    return SinusoidalDisturbance(np.zeros(n), z, z.copy(), z.copy())


def make_disturbance(kind: str, n: int, **params) -> SinusoidalDisturbance:
    """Build a disturbance from config values (``disturbance.kind`` and its keys)."""
    if kind == "paper":
        if n != 2:
            raise ConfigError(f"disturbance.kind = 'paper' is defined for 2 joints, the plant has {n}")
        return paper_disturbance()
    if kind == "none":
        return zero_disturbance(n)
    needed = {"constant": ("value",), "sinusoid": ("offset", "amplitude", "frequency", "phase")}.get(kind, ())
    for key in needed:
        if params.get(key) is None:
            raise ConfigError(f"disturbance.{key} is required for disturbance.kind = {kind!r}")
    if kind == "constant":
        d = zero_disturbance(n)
        value = np.asarray(params["value"], dtype=float)
        if value.shape != (n,):
            raise ConfigError(f"disturbance.value must be a list of {n} numbers, got {value.shape}")
        return SinusoidalDisturbance(value, d.amplitudes, d.frequencies, d.phases)
    if kind == "sinusoid":
        arrs = {}
        for key in ("amplitude", "frequency", "phase"):
            a = np.asarray(params[key], dtype=float)
            if a.shape != (n,):
                raise ConfigError(f"disturbance.{key} must be a list of {n} numbers, got {a.shape}")
            arrs[key] = a[:, None]
        off = np.asarray(params["offset"], dtype=float)
        if off.shape != (n,):
            raise ConfigError(f"disturbance.offset must be a list of {n} numbers, got {off.shape}")
        return SinusoidalDisturbance(off, arrs["amplitude"], arrs["frequency"], arrs["phase"])
    raise ConfigError(f"disturbance.kind = {kind!r} is not one of ['constant', 'none', 'paper', 'sinusoid']")
