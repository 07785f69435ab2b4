"""Per-step cost of the URDF/MJCF paths (issue: any robot), against the closed-form paper loop
measured in the same run.

    python benchmarks/bench_robots.py [--t-final 2]

Measures (1) one plant step alone: MuJoCo's mj_step with RK4 (MujocoPlant.step) and the
Pinocchio RK4 plant (4 ABA calls), for the 2- and 6-DOF examples; (2) one closed-loop step of
``fosmc.build.run`` (controller + nominal model + plant + checks, Python-driven): MuJoCo plant
with MuJoCo nominal, Pinocchio plant with Pinocchio nominal, and the paper's compiled loop.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from common import best_of, write
from fosmc.config import load_config
from fosmc.build import build_models, run

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def plant_step_us(cfg, steps: int = 20_000) -> float:
    _, plant, nominal = build_models(cfg)
    n = nominal.n
    q, dq = np.array(cfg.initial.q0), np.zeros(n)
    tau, td = np.zeros(n), np.zeros((3, n))
    qo, dqo = np.empty(n), np.empty(n)
    h = cfg.sim.dt

    def go():
        for _ in range(steps):
            plant.step(q, dq, tau, td, h, qo, dqo)

    return best_of(go, 3)[0] / steps * 1e6


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--t-final", type=float, default=2.0)
    args = ap.parse_args()
    T = args.t_final
    cases = {
        "paper compiled (closed form)": load_config("paper", {"sim.t_final": T}),
        "paper-arm MuJoCo plant, Pinocchio nominal": load_config(EXAMPLES / "paper-arm" / "config.toml", {"sim.t_final": T}),
        "arm6 MuJoCo plant, MuJoCo nominal": load_config(EXAMPLES / "arm6" / "config.toml", {"sim.t_final": T}),
        "arm6 Pinocchio plant, Pinocchio nominal": load_config(
            EXAMPLES / "arm6" / "config.toml",
            {"sim.t_final": T, "plant.kind": "pinocchio", "plant.model": str(EXAMPLES / "arm6" / "arm6.urdf")}),
    }
    out = {"t_final": T, "loop_us_per_step": {}, "plant_us_per_step": {}}
    for label, cfg in cases.items():
        steps = int(round(T / cfg.sim.dt)) + 1
        t0 = time.perf_counter()
        run(cfg)  # warm-up (compiles, loads the model)
        warm = time.perf_counter() - t0
        best, _ = best_of(lambda: run(cfg), 3)
        out["loop_us_per_step"][label] = best / steps * 1e6
        print(f"{label:45s} {best / steps * 1e6:8.2f} us/step  ({best:.2f} s for {T:g} s simulated; first run {warm:.2f} s)")
    base = out["loop_us_per_step"]["paper compiled (closed form)"]
    out["ratio_to_compiled"] = {k: v / base for k, v in out["loop_us_per_step"].items()}
    for label in list(cases)[1:]:
        us = plant_step_us(cases[label])
        out["plant_us_per_step"][label] = us
        print(f"plant step alone, {label:34s} {us:8.2f} us")
    print("ratio to the compiled closed-form loop:", {k: round(v, 1) for k, v in out["ratio_to_compiled"].items()})
    write("robots", out)


if __name__ == "__main__":
    main()
