"""Writing one run's outputs: result files, summary.json, config.toml and the standard plots."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from . import metrics
from .config import Config
from .result import Result


def run_summary(result: Result, cfg: Config) -> dict[str, Any]:
    return metrics.summary(
        result,
        settle_threshold=cfg.metrics.settle_threshold,
        transient=cfg.metrics.transient,
        t1=result.info.t1_bound,
    )


def write_run(result: Result, cfg: Config, out: str | Path, *, with_plots: bool = True,
              summary: dict[str, Any] | None = None, plot_processes: int = 1) -> dict[str, Any]:
    """Save result, summary.json, config.toml and (optionally) the standard PNG plots into
    ``out``; returns the summary (``summary`` if given, else computed). ``plot_processes``: see
    [`fosmc.plots.save_figures`][fosmc.plots.save_figures]."""
    out = Path(out)
    result.save(out)
    (out / "config.toml").write_text(cfg.to_toml())
    summary = dict(run_summary(result, cfg) if summary is None else summary)
    summary["message"] = result.info.message
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    if with_plots:
        from . import plots  # matplotlib: only when plots are written

        plots.save_figures(plots.standard_plots(result), out, processes=plot_processes)
    return summary
