"""The exported C controller (fosmc export c) against the simulated one, in one run: ns per
fosmc_step (double and float, gcc -O2 as the export's flags) on the inputs a `fosmc run` gave
the controller, against RealTimeController.step of the same config called from Python (what a
Python loop pays) and against the same compiled step (rt_step) called from a compiled loop (the
computation alone); sizeof(fosmc_state) and the worst-case stack of fosmc_step.

Cases: the paper arm (AFoIFxTSM explicit, 10 kHz, dq measured), `hardware` (semi-implicit
law, extended-state observer, dq = NULL) and the 6-DOF arm of examples/arm6 (kinematic tree).

    python benchmarks/bench_c.py [--reps 5]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from numba import njit

from common import write
from fosmc.build import run
from fosmc.c_export import export_c
from fosmc.c_library import CLibrary, recorded_inputs, stack_usage
from fosmc.config import load_config
from fosmc.realtime import RealTimeController, rt_step

ROOT = Path(__file__).resolve().parents[1]
CASES = {
    "paper": ("paper", {"sim.t_final": 2.0}),
    "hardware": ("hardware", {}),
    "arm6": (str(ROOT / "examples/arm6/config.toml"),
             {"plant.kind": "pinocchio", "plant.model": str(ROOT / "examples/arm6/arm6.urdf"), "sim.t_final": 1.0}),
}
TARGET_RATIO = 0.5  # paper: fosmc_step / RealTimeController.step at most this
STATE_TARGET = 16 * 1024  # bytes, the paper arm


@njit(cache=False, nogil=True)
def _compiled_loop(ids, P, L, W, X, R, p_nom, limit, lp, ls, t, q, dq, tau, tau_cmd):
    acc = 0.0
    for k in range(t.shape[0]):
        rt_step(ids, P, L, W, X, R, p_nom, limit, lp, ls, t[k], q[k], dq[k], tau, tau_cmd)
        acc += tau[0]
    return acc


def _inputs(cfg):
    """What the controller read at each sample of a run: t, the sensor's q, dq (None: no velocity)."""
    return recorded_inputs(cfg, run(cfg))


def _python_ns(rt, t, q, dq) -> float:
    """ns per RealTimeController.step over the inputs, from Python (the rows made beforehand:
    only the calls are timed)."""
    times, qs = t.tolist(), [np.ascontiguousarray(row) for row in q]
    dqs = None if dq is None else [np.ascontiguousarray(row) for row in dq]
    rt.reset()
    t0 = time.perf_counter()
    if dqs is None:
        for tk, qk in zip(times, qs):
            rt.step(tk, qk)
    else:
        for tk, qk, dqk in zip(times, qs, dqs):
            rt.step(tk, qk, dqk)
    return (time.perf_counter() - t0) / t.size * 1e9


def _compiled_ns(rt, t, q, dq) -> float:
    """ns per rt_step (the step RealTimeController.step calls) from a compiled loop."""
    rt.reset()
    dq = np.zeros_like(q) if dq is None else dq
    args = (rt._ids, rt._P, rt._L, rt._W, rt._X, rt._R, rt._p_nom, rt._limit, rt._lp, rt._ls)  # noqa: SLF001
    t0 = time.perf_counter()
    _compiled_loop(*args, t, q, dq, rt._tau, rt._tau_cmd)  # noqa: SLF001
    return (time.perf_counter() - t0) / t.size * 1e9


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=5, help="passes per figure (the best is kept); cases take turns")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="bench-c-"))
    cases = {}
    for name, (source, over) in CASES.items():
        cfg = load_config(source, over)
        export_c(cfg, work / name)
        libs = {real: CLibrary.build(work / name, real=real, out_dir=work / f"{name}-{real}") for real in ("double", "float")}
        rt = RealTimeController.from_config(cfg)
        t, q, dq = _inputs(cfg)
        _python_ns(rt, t[:100], q[:100], None if dq is None else dq[:100])  # compiled and warm
        _compiled_ns(rt, t[:100], q[:100], None if dq is None else dq[:100])
        cases[name] = (libs, rt, t, q, dq)
    times: dict[str, dict[str, list[float]]] = {name: {"c_double": [], "c_float": [], "python": [], "compiled": []}
                                                for name in cases}
    # pass by pass, the cases and the implementations take turns: the machine's speed drifts
    for _ in range(args.reps):
        for name, (libs, rt, t, q, dq) in cases.items():
            times[name]["c_double"].append(libs["double"].time_steps(t, q, dq, reps=1))
            times[name]["c_float"].append(libs["float"].time_steps(t, q, dq, reps=1))
            times[name]["python"].append(_python_ns(rt, t, q, dq))
            times[name]["compiled"].append(_compiled_ns(rt, t, q, dq))
    figures = {}
    for name, (libs, rt, t, q, dq) in cases.items():
        best = {k: min(v) for k, v in times[name].items()}
        ratio_py = statistics.median(c / p for c, p in zip(times[name]["c_double"], times[name]["python"]))
        ratio_compiled = statistics.median(c / p for c, p in zip(times[name]["c_double"], times[name]["compiled"]))
        stack = stack_usage(work / name)
        figures[name] = {
            "steps": int(t.size), "ns_per_step": best, "all_ns": times[name],
            "ratio_to_realtime_step": ratio_py, "ratio_to_compiled_rt_step": ratio_compiled,
            "state_bytes": {"double": libs["double"].state_size, "float": libs["float"].state_size},
            "stack_bytes": stack["bytes"], "stack_chain": stack["chain"],
        }
        print(f"{name:8s} fosmc_step {best['c_double']:7.0f} ns (float {best['c_float']:6.0f} ns); "
              f"RealTimeController.step from Python {best['python']:7.0f} ns (ratio {ratio_py:.2f}); its compiled "
              f"rt_step from a compiled loop {best['compiled']:6.0f} ns (ratio {ratio_compiled:.2f}); state "
              f"{libs['double'].state_size} B (float {libs['float'].state_size} B); stack {stack['bytes']} B "
              f"({' > '.join(stack['chain'])}; libm not counted)")
    paper = figures["paper"]
    ok = paper["ratio_to_realtime_step"] <= TARGET_RATIO and paper["state_bytes"]["double"] < STATE_TARGET
    print(f"targets (paper): fosmc_step <= {TARGET_RATIO} x RealTimeController.step, state < {STATE_TARGET} B: "
          f"{'met' if ok else 'NOT met'}")
    write("c", {"cases": figures, "targets": {"ratio_to_realtime_step": TARGET_RATIO, "state_bytes": STATE_TARGET},
                "met": ok})


if __name__ == "__main__":
    main()
