"""Monte Carlo of the paper scenario (+-30 % true masses), metrics-only logging, all cores; with
``--robot arm6``, of the 6-DOF example as a URDF plant (compiled tree dynamics), one seeded
draw of its [uncertainty] (+-20 % link masses and inertias, com shifts, payload, friction) per run.

    python benchmarks/bench_montecarlo.py [--n 1000] [--robot arm6] [--t-final 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from common import write
from pathlib import Path

from fosmc.batch import perturbed_configs, simulate_batch
from fosmc.config import load_config

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--robot", choices=["paper", "arm6"], default="paper")
    ap.add_argument("--t-final", type=float, default=None, help="seconds simulated per run (default: the config's)")
    args = ap.parse_args()
    horizon = {} if args.t_final is None else {"sim.t_final": args.t_final}
    if args.robot == "paper":
        base = load_config("paper", horizon)
        simulate_batch(perturbed_configs(base, 2, seed=99), workers=args.workers)  # warm the JIT and designs
        cfgs = perturbed_configs(base, args.n, seed=0, mass_spread=0.3)
    else:
        base = load_config(EXAMPLES / "arm6" / "config.toml", {"plant.kind": "pinocchio", **horizon,
                                                                 "plant.model": str(EXAMPLES / "arm6" / "arm6.urdf")})
        simulate_batch([base.with_overrides({"uncertainty.seed": 10**6 + i}) for i in range(2)], workers=args.workers)
        cfgs = [base.with_overrides({"uncertainty.seed": i}) for i in range(args.n)]
    t0 = time.perf_counter()
    last = [0.0]

    def progress(done: int, total: int) -> None:
        if time.perf_counter() - last[0] > 5 or done == total:
            last[0] = time.perf_counter()
            print(f"  {done}/{total} runs, {last[0] - t0:.1f} s", flush=True)

    batch = simulate_batch(cfgs, logging="metrics", workers=args.workers, progress=progress)
    wall = time.perf_counter() - t0
    rms = np.array([o.summary["e_rms"] for o in batch.outcomes if o.summary]).reshape(-1, base.initial.q0.__len__())
    print(f"{args.n} runs on {batch.workers} workers: {wall:.1f} s ({wall / args.n * 1e3:.1f} ms per run), "
          f"{len(batch.failed)} failed; e_rms median {np.median(rms, 0)}")
    write("montecarlo" if args.robot == "paper" else f"montecarlo_{args.robot}", {"robot": args.robot,
                                                                                   "t_final": cfgs[0].sim.t_final, "n": args.n, "workers": batch.workers, "wall_s": wall, "ms_per_run": wall / args.n * 1e3,
                         "failed": len(batch.failed), "e_rms_median": np.median(rms, 0).tolist(),
                         "targets": {"wall_s_1000_runs": 60}})


if __name__ == "__main__":
    main()
