"""Start-up of the real commands in a new process with a warm compilation cache, against
``python -c "import numba, matplotlib.pyplot"`` measured in the same run (ratios).

    python benchmarks/bench_coldstart.py [--repeat 5]

Commands: ``fosmc run paper`` (all plots), ``fosmc run paper --no-plots`` and
``fosmc config show paper``. Each is run once to warm the caches, then ``--repeat`` times,
interleaved with the baseline so that a slow moment of the machine hits all of them.
"""

from __future__ import annotations

import argparse
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import write

# seconds, x baseline; `config show` builds the scenario (it checks exactly what
# `run` checks: the model, the gains, M(q0), the memory), so it now imports numba like a run
TARGETS = {"run": (1.5, 2.5), "run --no-plots": (0.8, 1.5), "config show": (0.7, 1.2)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    fosmc = shutil.which("fosmc") or str(Path(sys.executable).parent / "fosmc")
    out = Path(tempfile.mkdtemp())
    commands = {
        "baseline": [sys.executable, "-c", "import numba, matplotlib.pyplot"],
        "run": [fosmc, "run", "paper", "--out", str(out / "plots")],
        "run --no-plots": [fosmc, "run", "paper", "--out", str(out / "no-plots"), "--no-plots"],
        "config show": [fosmc, "config", "show", "paper"],
    }
    times: dict[str, list[float]] = {name: [] for name in commands}
    for cmd in commands.values():
        subprocess.run(cmd, check=True, capture_output=True)  # warm the on-disk caches
    for _ in range(args.repeat):
        for name, cmd in commands.items():
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            times[name].append(time.perf_counter() - t0)
    plots = sorted(p.name for p in (out / "plots").glob("*.png"))
    shutil.rmtree(out)
    base = min(times["baseline"])
    rows = {}
    print(f"{'command':18s} {'min (s)':>8s} {'median':>8s} {'x import':>9s}   target")
    for name, ts in times.items():
        row = {"wall_s": ts, "min_s": min(ts), "median_s": statistics.median(ts), "ratio": min(ts) / base}
        rows[name] = row
        target = "" if name == "baseline" else f"<= {TARGETS[name][0]} s, <= {TARGETS[name][1]}x"
        print(f"{name:18s} {row['min_s']:8.2f} {row['median_s']:8.2f} {row['ratio']:9.2f}   {target}")
    print(f"plots written by fosmc run: {', '.join(plots)}")
    child_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    write("coldstart", {"commands": {k: " ".join(v[1:]) for k, v in commands.items()}, "rows": rows, "plots": plots,
                        "child_peak_rss_mb": child_mb,
                        "targets": {k: {"wall_s": a, "ratio": b} for k, (a, b) in TARGETS.items()}})


if __name__ == "__main__":
    main()
