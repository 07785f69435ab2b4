"""Two checkouts timed against each other, run for run: A/B ratios that survive a drifting machine.

    python benchmarks/bench_ab.py BASELINE_SRC [NEW_SRC] [--reps N] [--core C]

e.g. ``git worktree add /tmp/base <commit>`` then ``python benchmarks/bench_ab.py /tmp/base/src``.
This machine's speed drifts up to 2x within minutes and differs between cores, so timings taken
in separate runs of a benchmark compare nothing. Here one server process per checkout (both
pinned to the same core) builds the scenarios once; the driver then asks them in turn, A B B A
..., for one timed run each and reports the median of the per-pair ratios new / baseline
(measured here: within +-4 % when the code is the same). Needs Linux ``taskset``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
from pathlib import Path

from common import write

HERE = Path(__file__).resolve().parent
EXAMPLES = HERE.parent / "examples"

SERVER = r"""
import sys, time, warnings
import numpy as np
warnings.simplefilter("ignore")
from fosmc.build import build_scenario
from fosmc.config import load_config
from fosmc.realtime import RealTimeController
from fosmc.simulate import simulate
examples = sys.argv[1]
cases = {
    "paper 2 s": ("paper", {"sim.t_final": 2.0}, "auto"),
    "paper 0.01 s": ("paper", {"sim.t_final": 0.01}, "auto"),
    "paper 2 s, log_every 10": ("paper", {"sim.t_final": 2.0, "sim.log_every": 10}, "auto"),
    "hardware 2 s": ("hardware", {"sim.t_final": 2.0}, "auto"),
    "paper 0.05 s, python engine": ("paper", {"sim.t_final": 0.05}, "python"),
    "arm6 URDF 0.2 s, compiled": (examples + "/arm6/config.toml",
                                  {"sim.t_final": 0.2, "plant.kind": "pinocchio",
                                   "plant.model": examples + "/arm6/arm6.urdf"}, "auto"),
    "arm6 MuJoCo plant 0.05 s": (examples + "/arm6/config.toml", {"sim.t_final": 0.05}, "auto"),
}
built = {}
for name, (cfg, over, engine) in cases.items():
    sc = build_scenario(load_config(cfg, over))
    simulate(sc, engine=engine)
    built[name] = (sc, engine)
# the same loop in both checkouts: hardware with the differenced velocity (its setting before the
# estimator existed; where [estimator] is a key, the older sensor spelling says it)
try:
    diff = load_config("hardware", {"sim.t_final": 2.0, "estimator": {}, "sensor.velocity": "difference",
                                    "sensor.velocity_cutoff": 50.0})
except Exception:  # a checkout without [estimator]: its hardware is the differenced velocity
    diff = load_config("hardware", {"sim.t_final": 2.0})
built["hardware 2 s, differenced velocity"] = (build_scenario(diff), "auto")
simulate(built["hardware 2 s, differenced velocity"][0])
sc = build_scenario(load_config("hardware"))
rt = RealTimeController(sc.controller, sc.reference)
q, dq = np.array([0.5, 2.0]), np.zeros(2)
for _ in range(1000):
    rt.step(0.0, q, dq)
print("|".join([*built, "RealTimeController.step x 20000"]), flush=True)
for line in sys.stdin:
    name = line.strip()
    t0 = time.perf_counter()
    if name in built:
        simulate(built[name][0], engine=built[name][1])
    else:
        for k in range(20000):
            rt.step(k * 1e-3, q, dq)
    print(time.perf_counter() - t0, flush=True)
"""


def start(src: str, core: int) -> tuple[subprocess.Popen, list[str]]:
    env = {**os.environ, "PYTHONPATH": src, "NUMBA_NUM_THREADS": "1"}
    p = subprocess.Popen(["taskset", "-c", str(core), sys.executable, "-c", SERVER, str(EXAMPLES)],
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
    return p, p.stdout.readline().strip().split("|")


def ask(p: subprocess.Popen, name: str) -> float:
    p.stdin.write(name + "\n")
    p.stdin.flush()
    return float(p.stdout.readline())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("baseline", help="the baseline checkout's src/ directory")
    ap.add_argument("new", nargs="?", default=str(HERE.parent / "src"), help="default: this checkout's src/")
    ap.add_argument("--reps", type=int, default=20, help="timed pairs per case")
    ap.add_argument("--core", type=int, default=0)
    args = ap.parse_args()
    base, names = start(args.baseline, args.core)
    new, _ = start(args.new, args.core)
    out = {}
    print(f"{'case':34s} {'baseline min':>13s} {'new min':>10s} {'median new/base':>16s}")
    for name in names:
        ratios, tb, tn = [], [], []
        for i in range(args.reps):
            a, b = ((base, new) if i % 2 else (new, base))
            first, second = ask(a, name), ask(b, name)
            x, y = (first, second) if a is base else (second, first)
            tb.append(x)
            tn.append(y)
            ratios.append(y / x)
        out[name] = {"baseline_min_s": min(tb), "new_min_s": min(tn), "median_ratio": statistics.median(ratios)}
        print(f"{name:34s} {min(tb) * 1e3:10.3f} ms {min(tn) * 1e3:7.3f} ms {statistics.median(ratios):16.3f}")
    for p in (base, new):
        p.stdin.close()
        p.wait()
    write("ab", {"baseline": args.baseline, "new": args.new, "reps": args.reps, "cases": out})


if __name__ == "__main__":
    main()
