"""Real-time step from Python: RealTimeController.step on the paper controller (soe, dq measured)
and on the hardware controller as deployed (RealTimeController.from_config: the semi-implicit
law, the torque box and the extended-state observer, step(t, q) with q alone), and the hardware
controller with its estimator set to none (step(t, q, dq)): the estimator's own cost is the
difference of the last two.

    python benchmarks/bench_realtime.py
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from common import write
from fosmc.build import build_scenario
from fosmc.config import load_config
from fosmc.realtime import RealTimeController

CALLS, REPEATS = 100_000, 5


def _per_call(rt, h, dq) -> list[float]:
    q = np.array([0.5, 2.0])
    args = () if dq is None else (dq,)
    rt.step(0.0, q, *args)
    out = []
    for _ in range(REPEATS):
        rt.reset()
        t0 = time.perf_counter()
        for k in range(CALLS):
            rt.step(k * h, q, *args)
        out.append((time.perf_counter() - t0) / CALLS * 1e6)
    return out


def main() -> None:
    sc = build_scenario(load_config("paper", {"sim.t_final": 100.0}))
    cases = {
        "paper": (RealTimeController(sc.controller, sc.reference), 1e-4, np.zeros(2)),
        "hardware_eso": (RealTimeController.from_config(load_config("hardware", {"sim.t_final": 100.0})), 1e-3, None),
        "hardware_no_estimator": (RealTimeController.from_config(load_config(
            "hardware", {"sim.t_final": 100.0, "estimator": {}, "sensor.velocity": "measured"})), 1e-3, np.zeros(2)),
    }
    figures = {}
    for name, (rt, h, dq) in cases.items():
        per_call = _per_call(rt, h, dq)
        figures[name] = {"us_per_call": per_call, "min_us": min(per_call)}
        print(f"RealTimeController.step, {name}: min {min(per_call):.2f} us, median {statistics.median(per_call):.2f} "
              f"us per call")
    est = figures["hardware_eso"]["min_us"] - figures["hardware_no_estimator"]["min_us"]
    print(f"the estimator's own cost (hardware, min): {est:.2f} us per call")
    write("realtime", {"us_per_call": figures["paper"]["us_per_call"], "min_us": figures["paper"]["min_us"],
                       "cases": figures, "estimator_us": est, "targets": {"us_per_call": 5.0}})


if __name__ == "__main__":
    main()
