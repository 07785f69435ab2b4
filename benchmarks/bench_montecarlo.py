"""Monte Carlo of the paper scenario (+-30 % true masses), metrics-only logging, all cores.

    python benchmarks/bench_montecarlo.py [--n 1000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from common import write
from fosmc.batch import perturbed_configs, simulate_batch
from fosmc.config import load_config


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args()
    base = load_config("paper")
    simulate_batch(perturbed_configs(base, 2, seed=99), workers=args.workers)  # warm the JIT and designs
    cfgs = perturbed_configs(base, args.n, seed=0, mass_spread=0.3)
    t0 = time.perf_counter()
    last = [0.0]

    def progress(done: int, total: int) -> None:
        if time.perf_counter() - last[0] > 5 or done == total:
            last[0] = time.perf_counter()
            print(f"  {done}/{total} runs, {last[0] - t0:.1f} s", flush=True)

    batch = simulate_batch(cfgs, logging="metrics", workers=args.workers, progress=progress)
    wall = time.perf_counter() - t0
    rms = np.array([o.summary["e_rms"] for o in batch.outcomes if o.summary])
    print(f"{args.n} runs on {batch.workers} workers: {wall:.1f} s ({wall / args.n * 1e3:.1f} ms per run), "
          f"{len(batch.failed)} failed; e_rms median {np.median(rms, 0)}")
    write("montecarlo", {"n": args.n, "workers": batch.workers, "wall_s": wall, "ms_per_run": wall / args.n * 1e3,
                         "failed": len(batch.failed), "e_rms_median": np.median(rms, 0).tolist(),
                         "targets": {"wall_s_1000_runs": 60}})


if __name__ == "__main__":
    main()
