"""Shared helpers: timing, peak memory, machine description, JSON output."""

from __future__ import annotations

import json
import os
import platform
import resource
import statistics
import time
from pathlib import Path

OUT = Path(__file__).parent / "out"


def best_of(fn, repeat: int = 5) -> tuple[float, float]:
    """(min, median) wall time of ``fn()`` over ``repeat`` calls, after one warm-up call."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times)


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def machine() -> dict:
    import numba
    import numpy

    return {"python": platform.python_version(), "numpy": numpy.__version__, "numba": numba.__version__,
            "cpu_count": os.cpu_count(), "processor": platform.processor() or platform.machine(),
            "numba_threads": os.environ.get("NUMBA_NUM_THREADS")}


def write(name: str, data: dict) -> Path:
    OUT.mkdir(exist_ok=True)
    data = {"benchmark": name, "machine": machine(), "peak_rss_mb": peak_rss_mb(), **data}
    path = OUT / f"{name}.json"
    path.write_text(json.dumps(data, indent=2))
    print(f"wrote {path}")
    return path
