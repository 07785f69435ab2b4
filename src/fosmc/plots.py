"""Figures 3-8 of the paper (SPEC 8.8) as functions that return matplotlib Figures.

No pyplot: figures are built on ``matplotlib.figure.Figure`` so they work headless and never
open windows. Long signals are drawn as per-pixel min/max envelopes, so chattering stays
visible instead of being aliased away by decimation.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from .result import Result

MAX_COLUMNS = 3
COLORS = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown")


def envelope(t: np.ndarray, y: np.ndarray, max_points: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    """Keep min and max of y in each of max_points/2 bins (y 1-D)."""
    n = t.size
    if n <= max_points:
        return t, y
    bins = max_points // 2
    edges = np.linspace(0, n, bins + 1).astype(int)
    tt = np.empty(2 * bins)
    yy = np.empty(2 * bins)
    for b in range(bins):
        seg = y[edges[b] : edges[b + 1]]
        i_min, i_max = np.argmin(seg), np.argmax(seg)
        first, second = sorted((i_min, i_max))
        tt[2 * b], yy[2 * b] = t[edges[b] + first], seg[first]
        tt[2 * b + 1], yy[2 * b + 1] = t[edges[b] + second], seg[second]
    return tt, yy


def _window(r: Result, t_max: float | None) -> slice:
    return slice(0, r.t.size if t_max is None else int(np.searchsorted(r.t, t_max, "right")))


def _joint_panels(results: Mapping[str, Result], signal: str, ylabel: str, title: str,
                  t_max: float | None = None, log_panel: bool = False) -> Figure:
    first = next(iter(results.values()))
    n = getattr(first, signal).shape[1]
    rows = 2 if log_panel else 1
    ncol = min(n, MAX_COLUMNS)  # joints wrap into blocks of MAX_COLUMNS, each block `rows` high
    blocks = -(-n // ncol)
    fig = Figure(figsize=(5.0 * ncol, 3.4 * rows * blocks), layout="constrained")
    axes = np.atleast_2d(fig.subplots(rows * blocks, ncol, squeeze=False))
    for j in range(n):
        top, col = rows * (j // ncol), j % ncol
        ax = axes[top, col]
        for c, (label, r) in enumerate(results.items()):
            w = _window(r, t_max)
            y = getattr(r, signal)[:, j]
            ax.plot(*envelope(r.t[w], y[w]), color=COLORS[c % len(COLORS)], lw=1.0, label=label)
            if log_panel:
                axes[top + 1, col].semilogy(*envelope(r.t, np.abs(y) + 1e-300), color=COLORS[c % len(COLORS)], lw=0.8)
        ax.set_ylabel(f"{ylabel}{j + 1}")
        ax.grid(alpha=0.3)
        axes[top + rows - 1, col].set_xlabel("t (s)")
        if log_panel:
            axes[top + 1, col].set_ylabel(f"|{ylabel}{j + 1}| (log)")
            axes[top + 1, col].grid(alpha=0.3, which="both")
            axes[top + 1, col].set_ylim(bottom=1e-10)
    for j in range(n, blocks * ncol):
        for r_ in range(rows):
            axes[rows * (j // ncol) + r_, j % ncol].set_axis_off()
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title)
    return fig


def fig3_beta(results: Mapping[str, Result], t_max: float = 2.0) -> Figure:
    """Fig. 3: tracking error of the proposed method for several beta (linear and log panels)."""
    return _joint_panels(results, "e1", "e1", "Fig. 3 - tracking error for several beta", t_max, log_panel=True)


def fig4_positions(results: Mapping[str, Result], t_max: float | None = None) -> Figure:
    """Fig. 4: joint angles against the reference."""
    first = next(iter(results.values()))
    n = first.q.shape[1]
    ncol = min(n, MAX_COLUMNS)
    blocks = -(-n // ncol)
    fig = Figure(figsize=(5.0 * ncol, 3.4 * blocks), layout="constrained")
    axes = fig.subplots(blocks, ncol, squeeze=False).ravel()
    for ax in axes[n:]:
        ax.set_axis_off()
    for j in range(n):
        w = _window(first, t_max)
        axes[j].plot(first.t[w], first.qd[w, j], "k--", lw=1.2, label="reference")
        for c, (label, r) in enumerate(results.items()):
            w = _window(r, t_max)
            axes[j].plot(*envelope(r.t[w], r.q[w, j]), color=COLORS[c % len(COLORS)], lw=1.0, label=label)
        axes[j].set_xlabel("t (s)")
        axes[j].set_ylabel(f"theta{j + 1} (rad)")
        axes[j].grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Fig. 4 - position tracking")
    return fig


def fig5_errors(results: Mapping[str, Result], t_max: float = 2.0) -> Figure:
    """Fig. 5: tracking errors (linear over the transient, log over the whole run)."""
    return _joint_panels(results, "e1", "e1", "Fig. 5 - tracking error", t_max, log_panel=True)


def fig6_torque(results: Mapping[str, Result], joint: int, steady_from: float = 0.1) -> Figure:
    """Fig. 6a/6b: torque of one joint; left the first second (symlog), right from ``steady_from`` on."""
    fig = Figure(figsize=(10.0, 3.6), layout="constrained")
    ax_t, ax_s = fig.subplots(1, 2)
    for c, (label, r) in enumerate(results.items()):
        color = COLORS[c % len(COLORS)]
        w = _window(r, 1.0)
        ax_t.plot(*envelope(r.t[w], r.tau[w, joint]), color=color, lw=0.9, label=label)
        k = int(np.searchsorted(r.t, steady_from))
        ax_s.plot(*envelope(r.t[k:], r.tau[k:, joint]), color=color, lw=0.6, label=label)
    ax_t.set_yscale("symlog", linthresh=10.0)
    ax_t.set_title("transient (symlog)")
    ax_s.set_title(f"t >= {steady_from:g} s")
    for ax in (ax_t, ax_s):
        ax.set_xlabel("t (s)")
        ax.set_ylabel(f"u{joint + 1} (N m)")
        ax.grid(alpha=0.3)
    ax_t.legend(fontsize=8)
    n = next(iter(results.values())).tau.shape[1]
    fig.suptitle(f"Fig. 6{'ab'[joint]} - control input u{joint + 1}" if n == 2 else f"control input u{joint + 1}")
    return fig


def fig7_surfaces(results: Mapping[str, Result], t_max: float = 2.0) -> Figure:
    """Fig. 7: sliding variables."""
    return _joint_panels(results, "s", "s", "Fig. 7 - sliding surface", t_max, log_panel=True)


def fig8_estimates(results: Mapping[str, Result]) -> Figure:
    """Fig. 8: adaptive estimates xi_hat_1..3."""
    fig = Figure(figsize=(13.0, 3.4), layout="constrained")
    axes = fig.subplots(1, 3)
    for i in range(3):
        for c, (label, r) in enumerate(results.items()):
            axes[i].plot(*envelope(r.t, r.xi[:, i]), color=COLORS[c % len(COLORS)], lw=1.0, label=label)
        axes[i].set_xlabel("t (s)")
        axes[i].set_ylabel(f"xi_hat{i + 1}")
        axes[i].grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Fig. 8 - adaptive parameter estimates")
    return fig


def standard_figures(result: Result) -> dict[str, Figure]:
    """The plots written for a single run by ``fosmc run``."""
    one = {result.label or "run": result}
    figs = {"positions": fig4_positions(one), "errors": fig5_errors(one), "surfaces": fig7_surfaces(one),
            "estimates": fig8_estimates(one)}
    for j in range(result.tau.shape[1]):
        figs[f"torque_{j + 1}"] = fig6_torque(one, j)
    return figs


def save_figure(fig: Figure, path_stem, formats: Sequence[str] = ("png",)) -> list[str]:
    out = []
    for fmt in formats:
        path = f"{path_stem}.{fmt}"
        fig.savefig(path, dpi=130)
        out.append(path)
    return out
