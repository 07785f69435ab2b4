"""Real-time step from Python: RealTimeController.step(t, q, dq) on the paper controller (soe).

    python benchmarks/bench_realtime.py
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from common import write
from fosmc.config import load_config
from fosmc.realtime import RealTimeController
from fosmc.build import build_scenario


def main() -> None:
    sc = build_scenario(load_config("paper", {"sim.t_final": 100.0}))
    rt = RealTimeController(sc.controller, sc.reference)
    q, dq = np.array([0.5, 2.0]), np.zeros(2)
    rt.step(0.0, q, dq)
    per_call = []
    for rep in range(5):
        rt.reset()
        n = 100_000
        t0 = time.perf_counter()
        for k in range(n):
            rt.step(k * 1e-4, q, dq)
        per_call.append((time.perf_counter() - t0) / n * 1e6)
    print(f"RealTimeController.step: min {min(per_call):.2f} us, median {statistics.median(per_call):.2f} us per call")
    write("realtime", {"us_per_call": per_call, "min_us": min(per_call), "targets": {"us_per_call": 5.0}})


if __name__ == "__main__":
    main()
