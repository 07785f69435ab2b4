"""Scalar measures of a run.

* ``rms``: per joint, sqrt(mean over all K samples of e^2) on the uniform grid of [0, T]
  (Table 3's definition, transient included);
* ``settling_time``: first sample time after which |e| stays <= threshold to the end
  (None if it never does);
* ``chattering_index``: total variation of tau per second after ``transient`` seconds,
  sum_k |tau_{k+1} - tau_k| / (t_end - transient), per joint;
* ``tau_peak_steady``: max |tau| after ``transient`` seconds (ringing shows here, the initial
  kick does not);
* ``xi_rate``: mean growth rate of each adaptive estimate over the second half (drift);
* ``saturation_fraction``: per joint, the share of samples where the actuator changed the
  law's command or the applied torque sits on the torque box; ``tau_cmd_peak``: max |command| (``tau_peak`` is the applied torque's);
* ``e_peak_late``: max |e| over the second half of the run (what is left after convergence);
* ``overshoot``: per joint, how far e crossed zero against the sign of its initial value,
  max_k max(0, -sign(e_0) e_k) (0 for a zero initial error);
* ``xi_settled_after``: the last time the adaptive estimates differ from their final values
  by more than 1 % of ||xi_final|| (0 when they never do; how long the adaptation moved);
* ``estimation_error`` (runs with an estimator): per joint, the RMS of dq_hat - dq, the
  estimator's velocity error over the logged samples (``q_estimation_error``: the same for q);
* ``t1_bound`` comes from the controller (eq. 23).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .result import Result


def column_max(a: np.ndarray) -> np.ndarray:
    """``np.max(a, axis=0)`` of a 2-D array, a column at a time: numpy reduces axis 0 of an
    (K, n) array row by row, which costs ten times a contiguous reduction for n = 2. A maximum
    does not depend on the order, so this is the same array, except that where a column's
    largest value is a zero of both signs either zero may be returned (callers that keep signed
    zeros check for it)."""
    a = np.asarray(a, dtype=float)
    if a.ndim != 2 or not a.shape[0]:
        return np.max(a, axis=0)
    return np.array([a[:, j].max() for j in range(a.shape[1])])


def rms(e: np.ndarray) -> np.ndarray:
    e = np.asarray(e, dtype=float)
    if e.ndim != 2 or not e.shape[0]:
        return np.sqrt(np.mean(e**2, axis=0))
    # np.mean(e**2, axis=0) sums each column from its first row down, as a running sum does
    # (a contiguous 1-D sum would add pairwise and round differently): the last running sum of
    # a column is that sum, at a fifth of the cost for two columns (tested equal)
    return np.sqrt(np.array([np.cumsum(e[:, j] ** 2)[-1] for j in range(e.shape[1])]) / e.shape[0])


def settling_time(t: np.ndarray, e: np.ndarray, threshold: float) -> list[float | None]:
    """Per column: the earliest t_k with |e_j| <= threshold for all j >= k."""
    if not threshold > 0:
        raise ValueError(f"metrics.settle_threshold = {threshold!r} is out of range: must be > 0")
    e = np.abs(np.asarray(e, dtype=float).reshape(len(t), -1))
    out: list[float | None] = []
    for col in e.T:
        outside = np.nonzero(~(col <= threshold))[0]
        if outside.size == 0:
            out.append(float(t[0]))
        elif outside[-1] == len(t) - 1:
            out.append(None)
        else:
            out.append(float(t[outside[-1] + 1]))
    return out


def chattering_index(t: np.ndarray, tau: np.ndarray, transient: float) -> np.ndarray:
    tau = np.asarray(tau, dtype=float).reshape(len(t), -1)
    keep = t >= transient
    if keep.sum() < 2:
        return np.full(tau.shape[1], np.nan)
    seg_t = t[keep]
    tv = np.abs(np.diff(tau[keep], axis=0)).sum(axis=0)
    return tv / (seg_t[-1] - seg_t[0])


def peak_after(t: np.ndarray, x: np.ndarray, start: float) -> np.ndarray:
    """max |x| over t >= start, per column (NaN when no sample is that late)."""
    x = np.asarray(x, dtype=float).reshape(len(t), -1)
    keep = t >= start
    return column_max(np.abs(x[keep])) if keep.any() else np.full(x.shape[1], np.nan)


def saturation_fraction(tau: np.ndarray, tau_cmd: np.ndarray, limit=None) -> np.ndarray:
    """Per joint, the fraction of samples at which the actuator changed the law's command or the
    applied torque sits on the box |tau_i| = limit_i (a law that projects onto the box itself,
    the implicit one, commands torques inside it)."""
    tau, tau_cmd = np.asarray(tau, dtype=float), np.asarray(tau_cmd, dtype=float)
    if not tau.size:
        return np.full(tau.shape[-1], np.nan)
    hit = ~(tau == tau_cmd)
    if limit is not None:
        hit |= np.abs(tau) >= np.asarray(limit, dtype=float)
    if hit.ndim != 2:
        return np.mean(hit, axis=0)
    # the count of a column, exact in any order, over the samples: np.mean(hit, axis=0)
    return np.array([np.count_nonzero(hit[:, j]) for j in range(hit.shape[1])]) / hit.shape[0]


def overshoot(e: np.ndarray) -> np.ndarray:
    """Per joint, max(0, max_k -sign(e_0) e_k)."""
    e = np.asarray(e, dtype=float)
    against = -np.sign(e[0]) * e
    peak = column_max(against)
    if np.any(peak == 0.0):  # a zero error: np.maximum keeps the sign of the row-by-row maximum's zero
        peak = np.max(against, axis=0)
    return np.maximum(0.0, peak)


def xi_settled_after(t: np.ndarray, xi: np.ndarray, tol: float = 0.01) -> float:
    """The last t_k with ||xi_k - xi_final|| > tol ||xi_final|| (t_0 when there is none)."""
    xi = np.asarray(xi, dtype=float)
    d = xi - xi[-1]
    if d.ndim == 2 and d.shape[1]:
        # np.linalg.norm(d, axis=1), the squares summed left to right a column at a time
        # (numpy's order along a row; tested equal): a tenth of its cost on (K, 3)
        sq = d[:, 0] * d[:, 0]
        for j in range(1, d.shape[1]):
            sq += d[:, j] * d[:, j]
        dist = np.sqrt(sq)
    else:
        dist = np.linalg.norm(d, axis=1)
    far = dist > tol * np.linalg.norm(xi[-1])
    idx = np.nonzero(far)[0]
    return float(t[idx[-1]]) if idx.size else float(t[0])


def xi_rate(t: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """Mean growth rate of each adaptive estimate over the second half of the run (drift)."""
    xi = np.asarray(xi, dtype=float)
    k = len(t) // 2
    if len(t) < 2 or t[-1] == t[k]:
        return np.full(xi.shape[1], np.nan)
    return (xi[-1] - xi[k]) / (t[-1] - t[k])


def summary(result: Result, *, settle_threshold: float = 1e-3, transient: float = 1.0,
            t1: float | None = None) -> dict[str, Any]:
    """The metrics written to summary.json, over every sample (``result.full`` when the logs
    are thinned)."""
    src = result if result.full is None else result.full
    t, e1, tau, xi = src.t, src.e1, src.tau, src.xi
    tau_cmd = tau if src.tau_cmd is None else src.tau_cmd
    e_rms = rms(e1)
    out = {
        "label": result.label,
        "status": result.status,
        "t_final": float(t[-1]),
        "e_rms": e_rms.tolist(),
        "sum_rms": float(e_rms.sum()),
        "settle_threshold": settle_threshold,
        "settling_time": settling_time(t, e1, settle_threshold),
        "tau_peak": column_max(np.abs(tau)).tolist(),
        "tau_rms": rms(tau).tolist(),
        "transient": transient,
        "chattering": chattering_index(t, tau, transient).tolist(),
        "tau_peak_steady": peak_after(t, tau, transient).tolist(),
        "xi_rate": xi_rate(t, xi).tolist(),
        "tau_cmd_peak": column_max(np.abs(tau_cmd)).tolist(),
        "saturation_fraction": saturation_fraction(tau, tau_cmd, result.info.torque_limit).tolist(),
        "e_peak_late": column_max(np.abs(e1[len(t) // 2 :])).tolist(),
        "overshoot": overshoot(e1).tolist(),
        "xi_settled_after": xi_settled_after(t, xi),
        "e_final": e1[-1].tolist(),
        "xi_final": xi[-1].tolist(),
        "t1_bound": t1,
    }
    if result.info.faults:
        out["faults"] = [dict(f) for f in result.info.faults]
    if result.info.detection is not None:
        out["detection"] = dict(result.info.detection)
    if result.frame_position is not None:
        from .task import task_metrics

        out.update(task_metrics(result.t, result.frame_position, result.frame_reference, transient))
    if result.dq_hat is not None:
        out["estimation_error"] = rms(result.dq_hat - result.dq).tolist()
        out["q_estimation_error"] = rms(result.q_hat - result.q).tolist()
    return _nan_to_none(out)


def _nan_to_none(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, list):
        return [(v if math.isfinite(v) else None) if type(v) is float else _nan_to_none(v) for v in obj]
    if isinstance(obj, dict):
        return {k: _nan_to_none(v) for k, v in obj.items()}
    return obj
