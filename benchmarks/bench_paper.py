"""Paper scenario (AFoIFxTSM, h = 1e-4 s, T = 10 s, 100,001 samples): compiled loop vs the
Python-driven loop and vs full-memory Grunwald-Letnikov, all measured in this run.

    python benchmarks/bench_paper.py [--skip-slow]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys

import numpy as np

import fosmc.simulate
from common import best_of, write
from fosmc.build import build_scenario
from fosmc.config import load_config
from fosmc.plants import RK4Plant
from fosmc.simulate import simulate


def timed(overrides: dict, engine: str, plant_kind: str = "compiled", repeat: int = 5, fresh: bool = False):
    """Best and median of ``repeat`` runs after a warm-up; ``fresh`` drops the cached disturbance
    samples before each run (the cost of the first run on a grid)."""
    sc = build_scenario(load_config("paper", overrides))
    if plant_kind != "compiled":
        sc = dataclasses.replace(sc, plant=RK4Plant(sc.true_model))
    out = {}

    def go():
        if fresh:
            fosmc.simulate._SAMPLES.clear()
        out["r"] = simulate(sc, engine=engine)

    t_min, t_med = best_of(go, repeat)
    return t_min, t_med, out["r"]


PURE = """
import json, sys, time
import numpy as np
from fosmc.build import build_scenario
from fosmc.config import load_config
from fosmc.simulate import simulate
sc = build_scenario(load_config("paper", {"sim.t_final": float(sys.argv[1])}))
t0 = time.perf_counter()
r = simulate(sc, engine="python")
print(json.dumps({"wall_s": time.perf_counter() - t0, "steps": int(r.t.size), "q_last": r.q[-1].tolist()}))
"""


def pure_python(t_final: float) -> dict:
    """The same code with numba disabled (NUMBA_DISABLE_JIT=1): the project's pure-Python/numpy path."""
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run([sys.executable, "-c", PURE, str(t_final)], env=env, check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--skip-slow", action="store_true", help="skip the numpy-RK4 and gl-direct runs")
    args = ap.parse_args()
    steps = 100_001
    rows = {}
    t_min, t_med, ref = timed({}, "compiled")
    rows["compiled"] = {"wall_s": t_min, "median_s": t_med, "ns_per_step": t_min / steps * 1e9,
                        "note": "repeated run: operator design and disturbance samples cached"}
    t_min, t_med, _ = timed({}, "compiled", fresh=True)
    rows["compiled_first_on_grid"] = {"wall_s": t_min, "median_s": t_med, "ns_per_step": t_min / steps * 1e9,
                                      "note": "disturbance samples evaluated in every run"}
    t_min, t_med, py = timed({}, "python", repeat=2)
    rows["python_loop"] = {"wall_s": t_min, "median_s": t_med, "ns_per_step": t_min / steps * 1e9,
                           "max_abs_diff_vs_compiled": float(np.max(np.abs(py.tau - ref.tau)))}
    pure = pure_python(0.5)
    per_step = pure["wall_s"] / pure["steps"]
    k_last = pure["steps"] - 1
    rows["pure_python_no_jit"] = {"wall_s": per_step * steps, "ns_per_step": per_step * 1e9,
                                  "measured_steps": pure["steps"], "note": "measured on 0.5 s, scaled per step",
                                  "max_abs_q_diff_vs_compiled": float(np.max(np.abs(np.array(pure["q_last"]) - ref.q[k_last])))}
    if not args.skip_slow:
        t_min, t_med, _ = timed({}, "python", plant_kind="numpy", repeat=1)
        rows["python_loop_numpy_rk4"] = {"wall_s": t_min, "ns_per_step": t_min / steps * 1e9}
        t_min, t_med, gl = timed({"controller.fractional_method": "gl-direct"}, "compiled", repeat=1)
        rows["compiled_full_memory_gl"] = {"wall_s": t_min, "ns_per_step": t_min / steps * 1e9,
                                           "rms_diff_vs_soe": float(np.max(np.abs(
                                               np.sqrt(np.mean(gl.e1**2, 0)) - np.sqrt(np.mean(ref.e1**2, 0)))))}
    base = rows["compiled"]["wall_s"]
    for name, row in rows.items():
        row["ratio_vs_compiled"] = row["wall_s"] / base
    print(f"{'path':28s} {'wall (s)':>10s} {'ns/step':>10s} {'x compiled':>11s}")
    for name, row in rows.items():
        print(f"{name:28s} {row['wall_s']:10.4f} {row['ns_per_step']:10.0f} {row['ratio_vs_compiled']:11.1f}")
    print("compiled: a repeated run (designs and disturbance samples cached, as in a batch); "
          "compiled_first_on_grid: the disturbance evaluated in every run")
    write("paper", {"steps": steps, "rows": rows, "targets": {"compiled_wall_s": 0.048, "speedup_vs_python": 100}})


if __name__ == "__main__":
    main()
