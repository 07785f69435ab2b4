"""Figures 3-8 of the paper, and the plots of one run, as functions that return matplotlib Figures.

No pyplot: figures are built on ``matplotlib.figure.Figure`` so they work headless and never
open windows. Long signals are drawn as per-bin min/max envelopes, so chattering stays visible
instead of being aliased away by decimation.

Drawing time is matplotlib's layout and tick machinery, not the data: figures use fixed
margins (no constrained layout, which measures every label several times), at most about six
ticks per axis, no minor tick labels and plain ``1e-05`` log labels (no mathtext). A run's six
standard figures take about a third of the time they took with the defaults.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, LogFormatter, LogLocator, MaxNLocator, NullLocator

from .plot_worker import can_fork, fork_call, wait
from .result import Result

MAX_COLUMNS = 3
COLORS = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown")
DPI = 110


def _figure(rows: int, cols: int, panel: tuple[float, float] = (5.0, 3.4)) -> tuple[Figure, np.ndarray]:
    """A figure of rows x cols panels of ``panel`` inches with fixed margins (in inches)."""
    w, h = panel[0] * cols, panel[1] * rows
    fig = Figure(figsize=(w, h))
    axes = fig.subplots(rows, cols, squeeze=False, gridspec_kw=dict(
        left=0.8 / w, right=1 - 0.15 / w, bottom=0.5 / h, top=1 - 0.55 / h, wspace=0.3, hspace=0.45))
    return fig, axes


def _lean(ax, *, log: bool = False) -> None:
    """Few ticks, plain labels (see the module docstring)."""
    ax.xaxis.set_major_locator(MaxNLocator(6))
    if log:
        ax.yaxis.set_major_locator(LogLocator(numticks=6))
        ax.yaxis.set_minor_locator(NullLocator())
        ax.yaxis.set_major_formatter(LogFormatter(labelOnlyBase=True))
    else:
        ax.yaxis.set_major_locator(MaxNLocator(6))


def envelope(t: np.ndarray, y: np.ndarray, max_points: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    """Keep min and max of y (1-D) in each of at most max_points/2 bins of equal length (the
    last one shorter), in time order: chattering stays visible at any length, and the line
    reaches the end of the run (with bins of n // bins samples and the remainder left to one
    last bin, the last 19 % of a 9,901-sample run collapsed into two points)."""
    n = t.size
    if n <= max_points:
        return t, y
    width = -(-n // (max_points // 2))  # ceil: every sample falls in a bin
    bins = -(-n // width)
    padded = np.concatenate([y, np.full(bins * width - n, y[-1])]).reshape(bins, width)
    i_min, i_max = padded.argmin(axis=1), padded.argmax(axis=1)
    start = np.arange(bins) * width
    idx = np.column_stack([start + np.minimum(i_min, i_max), start + np.maximum(i_min, i_max)]).ravel()
    idx = np.minimum(idx, n - 1)
    if idx[-1] != n - 1:  # end the line at the last sample
        idx = np.append(idx, n - 1)
    return t[idx], y[idx]


def _signed_tick(v: float, _pos=None) -> str:
    """A symlog tick label with its sign (matplotlib's LogFormatter prints -10 as "10"), short:
    -1000, 0, 1e4."""
    if v == 0:
        return "0"
    sign, a = ("\u2212" if v < 0 else ""), abs(v)
    if a >= 1e4:
        e = int(round(math.log10(a)))
        return f"{sign}{a / 10**e:g}e{e}"
    return f"{sign}{a:g}"


def _window(r: Result, t_max: float | None) -> slice:
    return slice(0, r.t.size if t_max is None else int(np.searchsorted(r.t, t_max, "right")))


def _joint_panels(results: Mapping[str, Result], signal: str, ylabel: str, title: str,
                  t_max: float | None = None, log_panel: bool = False) -> Figure:
    first = next(iter(results.values()))
    n = getattr(first, signal).shape[1]
    rows = 2 if log_panel else 1
    ncol = min(n, MAX_COLUMNS)  # joints wrap into blocks of MAX_COLUMNS, each block `rows` high
    blocks = -(-n // ncol)
    fig, axes = _figure(rows * blocks, ncol)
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
        _lean(ax)
        axes[top + rows - 1, col].set_xlabel("t (s)")
        if log_panel:
            axes[top + 1, col].set_ylabel(f"|{ylabel}{j + 1}| (log)")
            axes[top + 1, col].grid(alpha=0.3)
            axes[top + 1, col].set_ylim(bottom=1e-10)
            _lean(axes[top + 1, col], log=True)
    for j in range(n, blocks * ncol):
        for r_ in range(rows):
            axes[rows * (j // ncol) + r_, j % ncol].set_axis_off()
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title)
    return fig


def fig3_beta(results: Mapping[str, Result], t_max: float = 2.0) -> Figure:
    """Fig. 3: tracking error of the proposed method for several beta (linear and log panels)."""
    return _joint_panels(results, "e1", "e1", "Fig. 3 - tracking error for several beta", t_max, log_panel=True)


def fig4_positions(results: Mapping[str, Result], t_max: float | None = None,
                   title: str = "Fig. 4 - position tracking") -> Figure:
    """Fig. 4: joint angles against the reference."""
    first = next(iter(results.values()))
    n = first.q.shape[1]
    ncol = min(n, MAX_COLUMNS)
    blocks = -(-n // ncol)
    fig, axes = _figure(blocks, ncol)
    axes = axes.ravel()
    for ax in axes[n:]:
        ax.set_axis_off()
    marks = first.info.reference_marks
    for j in range(n):
        w = _window(first, t_max)
        axes[j].plot(first.t[w], first.qd[w, j], "k--", lw=1.2, label="reference")
        if marks:
            tm, qm = np.asarray(marks["t"]), np.asarray(marks["q"])
            keep = tm <= (first.t[w][-1] if first.t[w].size else np.inf)
            axes[j].plot(tm[keep], qm[keep, j], "ko", ms=4, mfc="white", label="waypoints", zorder=5)
        for c, (label, r) in enumerate(results.items()):
            w = _window(r, t_max)
            axes[j].plot(*envelope(r.t[w], r.q[w, j]), color=COLORS[c % len(COLORS)], lw=1.0, label=label)
        axes[j].set_xlabel("t (s)")
        axes[j].set_ylabel(f"theta{j + 1} (rad)")
        axes[j].grid(alpha=0.3)
        _lean(axes[j])
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    return fig


def fig5_errors(results: Mapping[str, Result], t_max: float = 2.0, title: str = "Fig. 5 - tracking error") -> Figure:
    """Fig. 5: tracking errors (linear over the transient, log over the whole run)."""
    return _joint_panels(results, "e1", "e1", title, t_max, log_panel=True)


SYMLOG_LINTHRESH = 10.0  # N m: the transient panel's linear band
SYMLOG_ABOVE = 100.0  # N m: a first second whose torque stays within this is drawn on a linear axis


def fig6_torque(results: Mapping[str, Result], joint: int, steady_from: float = 0.1, paper: bool = True) -> Figure:
    """Fig. 6a/6b: torque of one joint; left the first second (symlog when its peak exceeds
    SYMLOG_ABOVE, as the explicit law's kick at t = 0 does; linear otherwise, where a symlog axis
    with ticks only at +-10 would hide the values between them), right from ``steady_from`` on.
    ``paper``: titled with the paper's figure number (on a two-joint arm)."""
    fig, axes = _figure(1, 2, (5.0, 3.6))
    ax_t, ax_s = axes[0]
    peak = 0.0
    for c, (label, r) in enumerate(results.items()):
        color = COLORS[c % len(COLORS)]
        w = _window(r, 1.0)
        ax_t.plot(*envelope(r.t[w], r.tau[w, joint]), color=color, lw=0.9, label=label)
        peak = max(peak, float(np.nanmax(np.abs(r.tau[w, joint]), initial=0.0)))
        k = int(np.searchsorted(r.t, steady_from))
        ax_s.plot(*envelope(r.t[k:], r.tau[k:, joint]), color=color, lw=0.6, label=label)
    if peak > SYMLOG_ABOVE:
        ax_t.set_yscale("symlog", linthresh=SYMLOG_LINTHRESH)
        ax_t.yaxis.set_major_formatter(FuncFormatter(_signed_tick))
        ax_t.yaxis.set_minor_locator(NullLocator())
        ax_t.set_title("transient (symlog)")
    else:
        ax_t.yaxis.set_major_locator(MaxNLocator(6))
        ax_t.set_title("transient")
    ax_s.set_title(f"t >= {steady_from:g} s")
    for ax in (ax_t, ax_s):
        ax.set_xlabel("t (s)")
        ax.set_ylabel(f"u{joint + 1} (N m)")
        ax.grid(alpha=0.3)
        ax.xaxis.set_major_locator(MaxNLocator(6))
    ax_s.yaxis.set_major_locator(MaxNLocator(6))
    ax_t.legend(fontsize=8)
    n = next(iter(results.values())).tau.shape[1]
    fig.suptitle(f"Fig. 6{'ab'[joint]} - control input u{joint + 1}" if paper and n == 2 else f"control input u{joint + 1}")
    return fig


def fig7_surfaces(results: Mapping[str, Result], t_max: float = 2.0, title: str = "Fig. 7 - sliding surface") -> Figure:
    """Fig. 7: sliding variables."""
    return _joint_panels(results, "s", "s", title, t_max, log_panel=True)


def fig8_estimates(results: Mapping[str, Result], title: str = "Fig. 8 - adaptive parameter estimates") -> Figure:
    """Fig. 8: adaptive estimates xi_hat_1..3."""
    fig, axes = _figure(1, 3, (4.3, 3.4))
    axes = axes[0]
    for i in range(3):
        for c, (label, r) in enumerate(results.items()):
            axes[i].plot(*envelope(r.t, r.xi[:, i]), color=COLORS[c % len(COLORS)], lw=1.0, label=label)
        axes[i].set_xlabel("t (s)")
        axes[i].set_ylabel(f"xi_hat{i + 1}")
        axes[i].grid(alpha=0.3)
        _lean(axes[i])
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    return fig


ZOOM = 0.2  # s: the window of the state-estimate figure's top row, at the end of the run


def state_estimate(result: Result) -> Figure:
    """The estimator's work (runs with ``[estimator]``): per joint, the true velocity and the
    estimate the law read over the last ZOOM seconds (top), and the error q̂̇ − q̇ over the whole
    run (bottom)."""
    n = result.dq.shape[1]
    ncol = min(n, MAX_COLUMNS)
    fig, axes = _figure(2, ncol)
    late = result.t >= result.t[-1] - ZOOM
    for j in range(min(n, ncol)):
        top, bottom = axes[0, j], axes[1, j]
        # small late velocities in mrad/s, so the tick labels stay short
        small = np.nanmax(np.abs(result.dq[late, j]), initial=0.0) < 0.1
        k, unit = (1e3, "mrad/s") if small else (1.0, "rad/s")
        top.plot(result.t[late], k * result.dq[late, j], color="black", lw=1.0, label="dq (true)")
        top.plot(result.t[late], k * result.dq_hat[late, j], color=COLORS[0], lw=0.8, label="dq_hat (read by the law)")
        top.set_ylabel(f"dq{j + 1} ({unit})")
        err = result.dq_hat[:, j] - result.dq[:, j]
        bottom.plot(*envelope(result.t, 1e3 * err), color=COLORS[1], lw=0.6)
        bottom.set_ylabel(f"dq_hat{j + 1} - dq{j + 1} (mrad/s)")
        bottom.set_xlabel("t (s)")
        for ax in (top, bottom):
            ax.grid(alpha=0.3)
            _lean(ax)
    axes[0, 0].legend(fontsize=8)
    kind = ((result.info.config or {}).get("estimator") or {}).get("kind", "")
    if kind in ("", "none"):  # logged for the momentum observer ([detection]): the sensor itself
        fig.suptitle(f"what the law read (the sensor, no estimator): the last {ZOOM:g} s, and the error over the run")
    else:
        fig.suptitle(f"state estimate ({kind}): the last {ZOOM:g} s, and the error over the run")
    return fig


def task_error(result: Result) -> Figure:
    """The tracking error of the frame ``metrics.frame`` (runs with it): the distance between the
    frame and where the reference puts it over the run, on a log scale (top), and its x, y, z
    components after ``metrics.transient`` (bottom), in mm."""
    fig, axes = _figure(2, 1, panel=(7.0, 3.0))
    top, bottom = axes[0, 0], axes[1, 0]
    diff = 1e3 * (result.frame_position - result.frame_reference)
    dist = np.linalg.norm(diff, axis=1)
    top.semilogy(*envelope(result.t, np.maximum(dist, 1e-9)), color="black", lw=0.8)
    top.set_ylabel("|x - x_d| (mm)")
    metrics = (result.info.config or {}).get("metrics") or {}
    late = result.t >= min(metrics.get("transient", 1.0), result.t[-1])
    for c, axis in enumerate("xyz"):
        bottom.plot(*envelope(result.t[late], diff[late, c]), color=COLORS[c], lw=0.7, label=axis)
    bottom.set_ylabel("x - x_d (mm), after the transient")
    bottom.set_xlabel("t (s)")
    bottom.legend(fontsize=8)
    for ax, log in ((top, True), (bottom, False)):
        ax.grid(alpha=0.3)
        _lean(ax, log=log)
    frame = metrics.get("frame", "")
    fig.suptitle(f"task-space error{f' of {frame!r}' if frame else ''}")
    return fig


def standard_plots(result: Result) -> dict[str, Callable[[], Figure]]:
    """The plots written for a single run by ``fosmc run``, as name -> function drawing the figure
    (the reproduction's figures, without the paper's figure numbers: a run is not the paper's)."""
    one = {result.label or "run": result}
    plots: dict[str, Callable[[], Figure]] = {
        "positions": lambda: fig4_positions(one, title="position tracking"),
        "errors": lambda: fig5_errors(one, title="tracking error"),
        "surfaces": lambda: fig7_surfaces(one, title="sliding surface"),
        "estimates": lambda: fig8_estimates(one, title="adaptive parameter estimates")}
    for j in range(result.tau.shape[1]):
        plots[f"torque_{j + 1}"] = functools.partial(fig6_torque, one, j, paper=False)
    if result.dq_hat is not None:
        plots["state_estimate"] = functools.partial(state_estimate, result)
    if result.frame_position is not None:
        plots["task_error"] = functools.partial(task_error, result)
    return plots


def save_figure(fig: Figure, path_stem, formats: Sequence[str] = ("png",), dpi: int = DPI) -> list[str]:
    out = []
    for fmt in formats:
        path = f"{path_stem}.{fmt}"
        # PNG at zlib level 1: a quarter of the encoding time of the default level 6, files 1.5x larger
        fig.savefig(path, dpi=dpi, **({"pil_kwargs": {"compress_level": 1}} if fmt == "png" else {}))
        out.append(path)
    return out


def save_figures(plots: Mapping[str, Callable[[], Figure]], directory, formats: Sequence[str] = ("png",), *,
                 processes: int = 1) -> list[str]:
    """Draw every plot (name -> function returning its Figure) and save it as
    ``directory/<name>.<fmt>``. With ``processes=2`` (and a POSIX ``fork``, in a process with no
    other threads), a forked child draws every second plot while this process draws the others:
    drawing is single-threaded CPU work inside matplotlib, so two cores halve it."""
    directory = Path(directory)
    items = list(plots.items())

    def draw(part) -> list[str]:
        return [p for name, make in part for p in save_figure(make(), directory / name, formats)]

    if processes < 2 or len(items) < 2 or not can_fork():
        return draw(items)
    child = fork_call(lambda: draw(items[1::2]))  # the odd plots in a child, the others here
    out = draw(items[0::2])
    if wait(child) != 0:
        raise RuntimeError("the process drawing the other half of the figures failed (its traceback is above)")
    return out + [str(directory / f"{name}.{fmt}") for name, _ in items[1::2] for fmt in formats]
