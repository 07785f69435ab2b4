"""Many closed-loop runs of configs in this process: ``simulate_batch`` (threads over
[`fosmc.many.run_many`][fosmc.many.run_many]) and seeded perturbations of one config (``perturbed_configs``).

The compiled loop releases the GIL, so threads use every core without copying models between
processes. A run that diverges or fails is recorded with its message and the others go on.
``logging`` chooses what is kept per run: ``"full"`` (the whole Result), ``"decimated"`` (every
``decimate``-th sample) or ``"metrics"`` (the summary only).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from .config import Config
from .errors import OptionError
from .many import RunRecord, decimate_result, run_many

__all__ = ["BatchResult", "simulate_batch", "perturbed_configs", "decimate_result"]


@dataclass(frozen=True, eq=False)
class BatchResult:
    outcomes: list[RunRecord]
    wall_time: float
    workers: int
    logging: str

    @property
    def failed(self) -> list[RunRecord]:
        return [o for o in self.outcomes if o.status != "ok"]

    def summaries(self) -> list[dict | None]:
        return [o.summary for o in self.outcomes]


def simulate_batch(
    configs: Sequence[Config],
    *,
    logging: str = "metrics",
    decimate: int = 10,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> BatchResult:
    """Run ``configs`` on threads; outcomes come back in the order of ``configs``."""
    workers = workers or os.cpu_count() or 1
    t0 = time.perf_counter()
    records = run_many(configs, backend="threads", workers=workers, logging=logging, decimate=decimate,
                       progress=progress)
    return BatchResult(records, time.perf_counter() - t0, workers, logging)


def perturbed_configs(
    base: Config, n: int, *, seed: int = 0, mass_spread: float = 0.3, q0_spread: float = 0.0
) -> list[Config]:
    """``n`` copies of ``base`` with true link masses scaled by U(1 - spread, 1 + spread) and
    initial angles shifted by U(-q0_spread, q0_spread); run i gets seed ``seed + i``."""
    if not 0 <= mass_spread < 1:
        raise OptionError("mass_spread", mass_spread, "0 <= mass_spread < 1")
    rng = np.random.default_rng(seed)
    masses = np.asarray(base.plant.masses) * rng.uniform(1 - mass_spread, 1 + mass_spread, (n, len(base.plant.masses)))
    shifts = rng.uniform(-q0_spread, q0_spread, (n, len(base.initial.q0)))
    return [
        base.with_overrides({"plant.masses": masses[i].tolist(), "initial.q0": (np.asarray(base.initial.q0) + shifts[i]).tolist(),
                             "seed": seed + i})
        for i in range(n)
    ]
