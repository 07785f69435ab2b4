"""Many closed-loop runs in one call.

``simulate_batch(configs)`` runs every config on a pool of worker threads (the compiled loop
releases the GIL, so threads use every core without copying models between processes). A run
that diverges or fails is recorded with its message and the others go on. ``logging``
chooses what is kept per run: ``"full"`` (the whole Result), ``"decimated"`` (every
``decimate``-th sample) or ``"metrics"`` (the summary only), so thousands of runs fit in memory.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from .config import Config
from .errors import DivergenceError
from .outputs import run_summary
from .result import SIGNALS, Result
from .runner import run

LOGGING = ("full", "decimated", "metrics")


@dataclass(frozen=True)
class RunOutcome:
    index: int
    status: str  # "ok", "diverged" or "error"
    message: str
    summary: dict[str, Any] | None
    result: Result | None
    wall_time: float


@dataclass
class BatchResult:
    outcomes: list[RunOutcome]
    wall_time: float
    workers: int
    logging: str
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def failed(self) -> list[RunOutcome]:
        return [o for o in self.outcomes if o.status != "ok"]

    def summaries(self) -> list[dict[str, Any] | None]:
        return [o.summary for o in self.outcomes]


def decimate_result(r: Result, every: int) -> Result:
    """Every ``every``-th sample (the last sample is always kept)."""
    idx = np.unique(np.r_[np.arange(0, r.t.size, every), r.t.size - 1])
    return Result(**{name: getattr(r, name)[idx] for name in SIGNALS}, metadata=dict(r.metadata))


def _one(i: int, cfg: Config, logging: str, decimate: int) -> RunOutcome:
    t0 = time.perf_counter()
    try:
        r = run(cfg)
        status, message = "ok", ""
    except DivergenceError as e:
        r, status, message = e.result, "diverged", str(e)
    except Exception as e:  # isolate every failure: the batch must finish
        return RunOutcome(i, "error", f"{type(e).__name__}: {e}", None, None, time.perf_counter() - t0)
    summary = run_summary(r, cfg)
    kept = {"full": r, "decimated": decimate_result(r, decimate), "metrics": None}[logging]
    return RunOutcome(i, status, message, summary, kept, time.perf_counter() - t0)


def simulate_batch(
    configs: Sequence[Config],
    *,
    logging: str = "metrics",
    decimate: int = 10,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> BatchResult:
    """Run ``configs`` in parallel; outcomes come back in the order of ``configs``."""
    if logging not in LOGGING:
        raise ValueError(f"logging = {logging!r} is not one of {LOGGING}")
    if decimate < 1:
        raise ValueError(f"decimate = {decimate!r} is out of range: must be >= 1")
    workers = workers or os.cpu_count() or 1
    t0 = time.perf_counter()
    outcomes: list[RunOutcome | None] = [None] * len(configs)
    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(_one, i, c, logging, decimate) for i, c in enumerate(configs)]
        for done, fut in enumerate(as_completed(futures), 1):
            o = fut.result()
            outcomes[o.index] = o
            if progress is not None:
                progress(done, len(configs))
    return BatchResult([o for o in outcomes if o is not None], time.perf_counter() - t0, workers, logging)


def perturbed_configs(
    base: Config, n: int, *, seed: int = 0, mass_spread: float = 0.3, q0_spread: float = 0.0
) -> list[Config]:
    """``n`` copies of ``base`` with true link masses scaled by U(1 - spread, 1 + spread) and
    initial angles shifted by U(-q0_spread, q0_spread); run i gets seed ``seed + i``."""
    if not 0 <= mass_spread < 1:
        raise ValueError(f"mass_spread = {mass_spread!r} is out of range: must satisfy 0 <= mass_spread < 1")
    rng = np.random.default_rng(seed)
    masses = np.asarray(base.plant.masses) * rng.uniform(1 - mass_spread, 1 + mass_spread, (n, len(base.plant.masses)))
    shifts = rng.uniform(-q0_spread, q0_spread, (n, len(base.initial.q0)))
    return [
        base.with_overrides({"plant.masses": masses[i].tolist(), "initial.q0": (np.asarray(base.initial.q0) + shifts[i]).tolist(),
                             "seed": seed + i})
        for i in range(n)
    ]
