"""Desired joint trajectories q_d(t) with analytic first and second derivatives.

Every reference has ``n`` joints and ``evaluate(t)`` returning ``(q_d, dq_d, ddq_d)``, each of
shape ``(T, n)`` for a time array ``t`` of shape ``(T,)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ._jit import kernel

from .errors import ConfigError

EXPONENTIAL, CONSTANT, SINUSOID, QUINTIC, SPLINE = 0, 1, 2, 3, 4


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


@dataclass(frozen=True, eq=False)
class SplineReference:
    """A piecewise polynomial q_d(t): on [b_j, b_(j+1)], q_d,i = sum_k c[k, j, i] (t - b_j)^(K - k)
    (scipy's PPoly layout: ``breaks`` (m + 1,), ``coefs`` (K + 1, m, n)); before b_0 and after
    b_m it is held at its end values (zero rate and acceleration)."""

    breaks: np.ndarray
    coefs: np.ndarray
    marks: tuple[np.ndarray, np.ndarray] | None = None  # (times, positions) of waypoints it passes through (plots)

    @classmethod
    def from_ppoly(cls, pp) -> "SplineReference":
        c = np.asarray(pp.c, dtype=float)
        return cls(np.ascontiguousarray(pp.x, dtype=float), np.ascontiguousarray(c if c.ndim == 3 else c[:, :, None]))

    @property
    def n(self) -> int:
        return self.coefs.shape[2]

    def packed(self) -> tuple[int, np.ndarray]:
        K1, m, n = self.coefs.shape
        return SPLINE, np.concatenate([[n, m, K1 - 1], self.breaks, self.coefs.ravel()])

    def evaluate(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        b, c = self.breaks, self.coefs
        m = c.shape[1]
        j = np.clip(np.searchsorted(b, t, side="right") - 1, 0, m - 1)
        x = np.clip(t, b[0], b[-1]) - b[j]
        inside = ((t > b[0]) & (t < b[-1]))[:, None]
        p, dp, ddp = c[0, j], np.zeros((t.size, self.n)), np.zeros((t.size, self.n))
        for k in range(1, c.shape[0]):  # Horner, with the first and (half the) second derivative
            ddp = ddp * x[:, None] + dp
            dp = dp * x[:, None] + p
            p = p * x[:, None] + c[k, j]
        return p, dp * inside, 2.0 * ddp * inside


def _quintic_pieces(t: np.ndarray, q: np.ndarray) -> list:
    """Per joint, the quintic spline (scipy PPoly, continuous jerk) through q at t, from rest to rest."""
    from scipy.interpolate import PPoly, make_interp_spline

    rest = [(1, 0.0), (2, 0.0)]
    return [PPoly.from_spline(make_interp_spline(t, q[:, i], k=5, bc_type=(rest, rest))) for i in range(q.shape[1])]


def waypoint_reference(times, positions, *, max_velocity=None, max_acceleration=None, max_jerk=None
                       ) -> SplineReference:
    """Through every waypoint at its time, a quintic spline (continuous jerk) starting and ending
    at rest (zero rate and acceleration). Without ``times``, the times are the fastest the limits
    allow for that spline ([`waypoint_times`][fosmc.references.waypoint_times])."""
    if times is None:
        times = waypoint_times(positions, max_velocity, max_acceleration, max_jerk)
    t, q = _profile_points("reference.times", times, "reference.positions", positions)
    pieces = _quintic_pieces(t, q)
    x = pieces[0].x
    keep = np.flatnonzero(np.diff(x) > 0)  # the spline's repeated end knots give intervals of length 0
    coefs = np.stack([p.c[:, keep] for p in pieces], axis=2)
    return SplineReference(np.ascontiguousarray(np.r_[x[keep], x[keep[-1] + 1]]), np.ascontiguousarray(coefs),
                           marks=(t, q))


# a rest-to-rest quintic over a move d in time T peaks at |v| = 15/8 d/T, |a| = 10/sqrt(3) d/T^2, |j| = 60 d/T^3
_QUINTIC_PEAKS = (15.0 / 8.0, 10.0 / np.sqrt(3.0), 60.0)
LIMIT_KEYS = ("reference.max_velocity", "reference.max_acceleration", "reference.max_jerk")


def limit_vector(name: str, value, n: int) -> np.ndarray:
    """A limit given as one value or one per joint, as (n,) (inf: none), or a ConfigError naming it."""
    if value is None:
        return np.full(n, np.inf)
    v = np.asarray(value, dtype=float).ravel()
    if v.size == 1:
        v = np.full(n, v[0])
    if v.size != n or not np.all(v > 0):
        raise ConfigError(f"{name} = {value!r}: one value or {n} values, each > 0 (inf: no limit)")
    return v


def spline_peaks(pieces) -> np.ndarray:
    """(3, n): the largest magnitude of the first three derivatives of each joint's piecewise
    polynomial, found at the roots of the next derivative and at the breakpoints (not sampled)."""
    out = np.zeros((3, len(pieces)))
    for i, p in enumerate(pieces):
        for r in range(3):
            d = p.derivative(r + 1)
            at = np.r_[p.x, d.derivative().roots(extrapolate=False)]
            at = at[np.isfinite(at)]
            out[r, i] = np.abs(d(at)).max()
    return out


def waypoint_times(positions, max_velocity=None, max_acceleration=None, max_jerk=None) -> np.ndarray:
    """Times for the waypoints: the quintic spline through them, from rest to rest, as fast as the
    limits (one value or one per joint; None: none) allow under one time scale. Each segment is
    first timed as a rest-to-rest quintic of its largest move; then every time is scaled by the
    one factor s that brings the spline's largest |v|/v_max, sqrt(|a|/a_max), cbrt(|j|/j_max) to
    1. A uniform scale keeps the spline's shape (v, a and j scale by 1/s, 1/s^2, 1/s^3), so the
    binding limit is met exactly and the others with room."""
    q = np.asarray(positions, dtype=float)
    if q.ndim != 2 or q.shape[0] < 2 or not np.all(np.isfinite(q)):
        raise ConfigError(f"reference.positions needs at least two rows of finite joint positions, got shape {q.shape}")
    n = q.shape[1]
    limits = [limit_vector(k, v, n) for k, v in zip(LIMIT_KEYS, (max_velocity, max_acceleration, max_jerk))]
    if all(np.all(np.isinf(lim)) for lim in limits):
        raise ConfigError("reference.times is missing: give the waypoints' times, or limits to time them by "
                          "(reference.max_velocity, max_acceleration, max_jerk; the model has no velocity limits)")
    d = np.abs(np.diff(q, axis=0))
    still = np.flatnonzero(d.max(axis=1) == 0.0)
    if still.size:
        raise ConfigError(f"reference.positions: rows {still[0]} and {still[0] + 1} are the same waypoint; give "
                          "reference.times for a pause")
    seg = np.zeros(d.shape[0])
    for r, (lim, c) in enumerate(zip(limits, _QUINTIC_PEAKS)):
        seg = np.maximum(seg, ((c * d / lim) ** (1.0 / (r + 1))).max(axis=1))
    if not np.all(seg > 0):
        moving = np.flatnonzero(~(seg > 0))[0]
        raise ConfigError(f"reference.positions: the joints that move between rows {moving} and {moving + 1} have no "
                          "limit (reference.max_velocity, max_acceleration, max_jerk)")
    times = np.r_[0.0, np.cumsum(seg)]
    peaks = spline_peaks(_quintic_pieces(times, q))
    scale = max(float(np.max((peaks[r] / lim) ** (1.0 / (r + 1)))) for r, lim in enumerate(limits))
    return times * scale * (1.0 + 1e-9)  # the margin: the peaks are exact to rounding


def _profile_points(tname: str, times, qname: str, positions) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(times, dtype=float)
    q = np.asarray(positions, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ConfigError(f"{tname} needs at least two times, got {np.shape(times)}")
    if q.ndim != 2 or q.shape[0] != t.size:
        raise ConfigError(f"{qname} needs one row of joint positions per time ({t.size}), got shape {np.shape(positions)}")
    bad = np.flatnonzero(~np.isfinite(t)).tolist() + np.flatnonzero(~np.isfinite(q).all(axis=1)).tolist()
    if bad:
        raise ConfigError(f"{tname}/{qname}: row {bad[0]} is not finite")
    step = np.flatnonzero(np.diff(t) <= 0)
    if step.size:
        raise ConfigError(f"{tname}: times must increase; row {step[0] + 1} ({t[step[0] + 1]!r}) is not after row "
                          f"{step[0]} ({t[step[0]]!r})")
    return t, q


def file_reference(path) -> SplineReference:
    """A recorded trajectory: a CSV with a header naming ``t, q1 .. qn`` and optionally ``dq1 ..
    dqn`` and ``ddq1 .. ddqn`` (spaces around the commas ignored; times increasing, not
    necessarily uniform), or a run's ``result.npz`` (its t, q, dq). Derivatives the file gives
    are used as given (a quintic Hermite with q, dq, ddq; a cubic Hermite with q, dq); without
    them an interpolating cubic spline."""
    from pathlib import Path

    from scipy.interpolate import BPoly, CubicHermiteSpline, CubicSpline, PPoly

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"reference.path = {str(path)!r}: no such file")
    if path.suffix == ".npz":
        with np.load(path) as data:
            missing = [k for k in ("t", "q", "dq") if k not in data.files]
            if missing:
                raise ConfigError(f"reference.path = {str(path)!r}: not a fosmc result.npz (no {missing})")
            cols = {"t": data["t"], "q": data["q"], "dq": data["dq"], "ddq": None}
    else:
        cols = _read_csv(path)
    t, q = _profile_points(f"reference.path {path.name}: t", cols["t"], "q columns", cols["q"])
    dq, ddq = cols["dq"], cols["ddq"]
    if dq is not None and ddq is not None:
        pieces = [PPoly.from_bernstein_basis(BPoly.from_derivatives(t, np.stack([q[:, i], dq[:, i], ddq[:, i]], axis=1)))
                  for i in range(q.shape[1])]
        return SplineReference(np.ascontiguousarray(t), np.ascontiguousarray(np.stack([p.c for p in pieces], axis=2)))
    spline = CubicHermiteSpline(t, q, dq, axis=0) if dq is not None else CubicSpline(t, q, axis=0)
    return SplineReference.from_ppoly(spline)


def _read_csv(path) -> dict:
    import csv

    with open(path, newline="") as fh:
        rows = [[cell.strip() for cell in row] for row in csv.reader(fh) if row and any(c.strip() for c in row)]
    if not rows:
        raise ConfigError(f"reference.path = {str(path)!r}: empty")
    header, body = rows[0], rows[1:]
    if not header or header[0] != "t":
        raise ConfigError(f"reference.path = {str(path)!r}: the header must start with t, then q1 .. qn (got {header[:4]})")
    try:
        data = np.array([[float(c) for c in row] for row in body], dtype=float).reshape(len(body), len(header))
    except ValueError:
        raise ConfigError(f"reference.path = {str(path)!r}: every row needs {len(header)} numbers") from None

    def block(prefix):
        names = [h for h in header if h.startswith(prefix) and h[len(prefix):].isdigit()]
        if not names:
            return None
        order = sorted(names, key=lambda h: int(h[len(prefix):]))
        if [int(h[len(prefix):]) for h in order] != list(range(1, len(order) + 1)):
            raise ConfigError(f"reference.path = {str(path)!r}: columns {prefix}1 .. {prefix}{len(order)} expected")
        return data[:, [header.index(h) for h in order]]

    q, dq, ddq = block("q"), block("dq"), block("ddq")
    if q is None:
        raise ConfigError(f"reference.path = {str(path)!r}: no q1 .. qn columns")
    for name, b in (("dq", dq), ("ddq", ddq)):
        if b is not None and b.shape != q.shape:
            raise ConfigError(f"reference.path = {str(path)!r}: {name} columns must match the q columns ({q.shape[1]})")
    if ddq is not None and dq is None:
        raise ConfigError(f"reference.path = {str(path)!r}: ddq columns need dq columns")
    return {"t": data[:, 0], "q": q, "dq": dq, "ddq": ddq}


PRECOMPUTED = -1  # for the loops: a reference without a compiled form, sampled beforehand


@kernel
def spline_eval(rp, t, qd, dqd, ddqd):
    """SplineReference.packed's q_d, q_d', q_d'' at t (an ordinary call, not inlined: the loop's
    compile time does not grow with it)."""
    n, m, K = int(rp[0]), int(rp[1]), int(rp[2])
    b, c = 3, 3 + m + 1
    if t <= rp[b]:
        j, x, inside = 0, 0.0, False
    elif t >= rp[b + m]:
        j, x, inside = m - 1, rp[b + m] - rp[b + m - 1], False
    else:
        lo, hi = 0, m - 1  # the interval j with b_j <= t < b_(j+1)
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if rp[b + mid] <= t:
                lo = mid
            else:
                hi = mid - 1
        j, x, inside = lo, t - rp[b + lo], True
    for i in range(n):
        p = rp[c + j * n + i]
        dp = ddp = 0.0
        for k in range(1, K + 1):
            ddp = ddp * x + dp
            dp = dp * x + p
            p = p * x + rp[c + (k * m + j) * n + i]
        qd[i] = p
        dqd[i] = dp if inside else 0.0
        ddqd[i] = 2.0 * ddp if inside else 0.0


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
    elif kind == SPLINE:
        spline_eval(rp, t, qd, dqd, ddqd)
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
    elif kind == "waypoints":
        if params.get("positions") is None:
            raise ConfigError("reference.positions is required for reference.kind = 'waypoints'")
        ref = waypoint_reference(params.get("times"), params["positions"], max_velocity=params.get("max_velocity"),
                                 max_acceleration=params.get("max_acceleration"), max_jerk=params.get("max_jerk"))
    elif kind == "file":
        if not params.get("path"):
            raise ConfigError("reference.path is required for reference.kind = 'file'")
        ref = file_reference(params["path"])
    else:
        raise ConfigError(f"reference.kind = {kind!r} is not one of ['constant', 'file', 'paper', 'quintic', 'sinusoid', "
                          "'waypoints']")
    if ref.n != n:
        raise ConfigError(f"reference.kind = {kind!r} has {ref.n} joints but the plant has {n}")
    return ref
