"""Writing one run's outputs: result files, summary.json and the standard plots."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from . import metrics, plots
from .config import Config
from .result import Result


def run_summary(result: Result, cfg: Config) -> dict[str, Any]:
    return metrics.summary(
        result,
        settle_threshold=cfg.metrics.settle_threshold,
        transient=cfg.metrics.transient,
        t1=result.metadata.get("t1_bound"),
    )


def write_run(result: Result, cfg: Config, out: str | Path, *, with_plots: bool = True) -> dict[str, Any]:
    """Save result, summary.json, config.toml and (optionally) the standard PNG plots into ``out``."""
    out = Path(out)
    result.save(out)
    (out / "config.toml").write_text(cfg.to_toml())
    summary = run_summary(result, cfg)
    summary["message"] = result.metadata.get("message", "")
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    if with_plots:
        for name, fig in plots.standard_figures(result).items():
            plots.save_figure(fig, out / name)
    return summary
