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

CALLS, REPEATS = 20_000, 15


def _timed(rt, h, dq) -> float:
    """us per call of one pass of CALLS steps from t = 0."""
    q = np.array([0.5, 2.0])
    args = () if dq is None else (dq,)
    rt.reset()
    t0 = time.perf_counter()
    for k in range(CALLS):
        rt.step(k * h, q, *args)
    return (time.perf_counter() - t0) / CALLS * 1e6


def main() -> None:
    sc = build_scenario(load_config("paper", {"sim.t_final": 100.0}))
    cases = {
        "paper": (RealTimeController(sc.controller, sc.reference), 1e-4, np.zeros(2)),
        "hardware_eso": (RealTimeController.from_config(load_config("hardware", {"sim.t_final": 100.0})), 1e-3, None),
        "hardware_no_estimator": (RealTimeController.from_config(load_config(
            "hardware", {"sim.t_final": 100.0, "estimator": {}, "sensor.velocity": "measured"})), 1e-3, np.zeros(2)),
    }
    # the cases take turns, pass by pass: this machine's speed drifts within seconds, so only
    # figures measured side by side compare (the estimator's cost is a difference of two)
    times: dict[str, list[float]] = {name: [] for name in cases}
    for name, (rt, h, dq) in cases.items():
        _timed(rt, h, dq)  # compiled and warm
    for _ in range(REPEATS):
        for name, (rt, h, dq) in cases.items():
            times[name].append(_timed(rt, h, dq))
    figures = {}
    for name, per_call in times.items():
        figures[name] = {"us_per_call": per_call, "min_us": min(per_call), "median_us": statistics.median(per_call)}
        print(f"RealTimeController.step, {name}: min {min(per_call):.2f} us, median {statistics.median(per_call):.2f} "
              f"us per call")
    pairs = [a - b for a, b in zip(times["hardware_eso"], times["hardware_no_estimator"])]
    est = statistics.median(pairs)
    print(f"the estimator's own cost (hardware; median of the pass-by-pass differences): {est:.2f} us per call")
    write("realtime", {"us_per_call": figures["paper"]["us_per_call"], "min_us": figures["paper"]["min_us"],
                       "cases": figures, "estimator_us": est, "targets": {"us_per_call": 5.0}})


if __name__ == "__main__":
    main()
