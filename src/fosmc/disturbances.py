"""External torque disturbances tau_d(t): sums of sinusoids plus a constant, per joint, and
optionally a step.

tau_d,i(t) = offset_i + sum_k amplitudes[i, k] sin(frequencies[i, k] t + phases[i, k])
             + step_i [t >= step_time].
``evaluate(t)`` returns shape ``(T, n)``. Each distinct (frequency, phase) is evaluated once
per time (the paper's two joints share sin 10t), terms with zero amplitude are skipped, and
each joint adds its terms in the order k = 0, 1, ...: the values are those of the formula
evaluated term by term.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._jit import kernel
from .errors import ConfigError


_BLOCK = 4096


@kernel
def _combine(offset, amplitudes, term, sines, out):
    """out[j, i] = offset_i + sum_k amplitudes[i, k] sines[term[i, k], j] (terms with term -1 skipped)."""
    n, m = amplitudes.shape
    for j in range(out.shape[0]):
        for i in range(n):
            acc = offset[i]
            for k in range(m):
                u = term[i, k]
                if u >= 0:
                    acc = acc + amplitudes[i, k] * sines[u, j]
            out[j, i] = acc


@dataclass(frozen=True, eq=False)
class SinusoidalDisturbance:
    offset: np.ndarray
    amplitudes: np.ndarray
    frequencies: np.ndarray
    phases: np.ndarray
    step: np.ndarray | None = None  # (n,) added from step_time on
    step_time: float = 0.0

    @property
    def n(self) -> int:
        return self.offset.size

    def packed(self) -> np.ndarray:
        """The parameters as one vector (what identifies this disturbance's values)."""
        step = [] if self.step is None else [self.step_time, *np.ravel(self.step)]
        return np.concatenate([[self.n, self.amplitudes.shape[1]], np.ravel(self.offset), np.ravel(self.amplitudes),
                               np.ravel(self.frequencies), np.ravel(self.phases), step]).astype(float)

    def evaluate(self, t):
        t = np.ascontiguousarray(np.atleast_1d(np.asarray(t, dtype=float)))
        n, m = self.amplitudes.shape
        unique: dict[tuple[float, float], int] = {}
        term = np.full((n, m), -1, dtype=np.int64)
        for i in range(n):
            for k in range(m):
                if self.amplitudes[i, k] != 0.0:
                    term[i, k] = unique.setdefault((float(self.frequencies[i, k]), float(self.phases[i, k])), len(unique))
        out = np.empty((t.size, n))
        offset = np.ascontiguousarray(self.offset, dtype=float)
        amplitudes = np.ascontiguousarray(self.amplitudes, dtype=float)
        sines = np.empty((len(unique), min(t.size, _BLOCK)))
        for a in range(0, t.size, _BLOCK):  # in blocks, so the sines stay in cache
            tb = t[a : a + _BLOCK]
            sb = sines[:, : tb.size]
            for (f, ph), u in unique.items():  # numpy's vectorised sine: twice as fast as a scalar loop
                np.multiply(f, tb, out=sb[u])
                sb[u] += ph
                np.sin(sb[u], out=sb[u])
            _combine(offset, amplitudes, term, sb, out[a : a + _BLOCK])
        if self.step is not None:
            out[t >= self.step_time] += np.asarray(self.step, dtype=float)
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


def make_disturbance(kind: str, n: int, *, step=None, step_time=None, **params) -> SinusoidalDisturbance:
    """Build a disturbance from config values (``disturbance.kind`` and its keys; ``step`` (n
    values) is added from ``step_time`` on, to any kind)."""
    d = _make(kind, n, **params)
    if step is None:
        if step_time is not None:
            raise ConfigError("disturbance.step_time needs disturbance.step (the step's size per joint, N m)")
        return d
    value = np.asarray(step, dtype=float)
    if value.shape != (n,):
        raise ConfigError(f"disturbance.step must be a list of {n} numbers, got {value.shape}")
    if step_time is None or not step_time >= 0:
        raise ConfigError(f"disturbance.step_time = {step_time!r}: the step's time (s, >= 0) is required with "
                          "disturbance.step")
    return SinusoidalDisturbance(d.offset, d.amplitudes, d.frequencies, d.phases, value, float(step_time))


def _make(kind: str, n: int, **params) -> SinusoidalDisturbance:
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
