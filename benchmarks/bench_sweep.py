"""The built-in robustness study through `fosmc sweep` (worker processes, Parquet table), against
the thread batch of the same configs measured in the same run (the fast-path Monte Carlo).

    python benchmarks/bench_sweep.py [--n 500]      # n draws per controller; 2n runs in all
"""

from __future__ import annotations

import argparse
import tempfile
import time

from common import write
from fosmc.batch import simulate_batch
from fosmc.config import load_config
from fosmc.sweep import load_study, plan, sweep


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=500)
    args = ap.parse_args()
    spec = load_study("robustness", {"study.n": args.n})
    runs = plan(spec)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        info = sweep(spec, tmp, workers=2)
        t_sweep = time.perf_counter() - t0
    configs = [load_config(spec.base, r.overrides) for r in runs]
    t0 = time.perf_counter()
    batch = simulate_batch(configs, logging="metrics", workers=2)
    t_batch = time.perf_counter() - t0
    print(f"{len(runs)} runs: sweep (2 processes, parquet) {t_sweep:.1f} s, status {info['status']}; "
          f"thread batch {t_batch:.1f} s ({len(batch.failed)} diverged); ratio {t_sweep / t_batch:.2f}")
    write("sweep", {"runs": len(runs), "sweep_s": t_sweep, "batch_s": t_batch, "ratio": t_sweep / t_batch,
                    "status": info["status"], "targets": {"sweep_s_for_1000": 60.0}})


if __name__ == "__main__":
    main()
