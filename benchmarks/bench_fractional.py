"""Fractional operators per the design protocol: input sin t + 0.3 e^-t + 0.01 noise (seed 0),
streaming checked against the reference before timing, JIT warmed, single thread.

    NUMBA_NUM_THREADS=1 python benchmarks/bench_fractional.py
"""

from __future__ import annotations

import time

import numpy as np

from common import best_of, write
import fosmc.fractional as fr
from fosmc.fractional.kernels import frac_apply
from fosmc.fractional.operator import _cached


def signal(n: int, h: float, channels: int = 1) -> np.ndarray:
    t = np.arange(n) * h
    rng = np.random.default_rng(0)
    x = np.sin(t) + 0.3 * np.exp(-t)
    return np.ascontiguousarray(np.column_stack([x + 0.01 * rng.standard_normal(n) for _ in range(channels)]))


def compiled_ns(op, x) -> float:
    out_i, out_d = np.empty_like(x), np.empty_like(x)
    t_min, _ = best_of(lambda: frac_apply(op.code, op.params, op.init_state(x.shape[1]), x, out_i, out_d), 3)
    return t_min / (x.shape[0] * x.shape[1]) * 1e9


def main() -> None:
    h, beta = 1e-4, 0.99
    rows = []
    for n in (20_001, 200_001):
        x = signal(n, h)
        ref_i = fr.integral(x, 1 - beta, h, method="pi-direct")
        for method, ref_method in (("soe", "pi-direct"), ("gl", "gl-direct")):
            _cached.cache_clear()
            t0 = time.perf_counter()
            op = fr.design(beta, h, (n - 1) * h, method=method)
            design_s = time.perf_counter() - t0
            ref = fr.derivative(x[:2001], beta, h, method=ref_method)
            got = fr.derivative(x[:2001], beta, h, method=method)
            assert np.max(np.abs(got - ref)) <= 2e-7 * np.max(np.abs(ref)), "streaming disagrees with reference"
            rows.append({"method": method, "N": n, "K": op.n_modes, "design_s": design_s,
                         "ns_per_step_channel": compiled_ns(op, x)})
        # full-memory GL, compiled streaming (O(N) per step) and numpy FFT offline, same input
        op = fr.design(beta, h, (n - 1) * h, method="gl-direct")
        rows.append({"method": "gl-direct (compiled streaming)", "N": n, "ns_per_step_channel": compiled_ns(op, x)
                     if n <= 20_001 else None})
        t_fft, _ = best_of(lambda: fr.derivative(x, beta, h, method="gl-direct"), 3)
        rows.append({"method": "gl-direct (numpy FFT offline)", "N": n, "ns_per_step_channel": t_fft / n * 1e9})
        del ref_i
    # per-step cost from a Python loop (one call per sample)
    x = signal(20_001, h, 2)
    op = fr.design(beta, h, 2.0, method="soe")
    st = op.init_state(2)
    op.step(op.init_state(2), x[0])  # compile this signature before timing
    t0 = time.perf_counter()
    for k in range(x.shape[0]):
        op.step(st, x[k])
    python_step_ns = (time.perf_counter() - t0) / x.shape[0] * 1e9
    # batch: B runs x 2 joints as channels of one operator
    batch = []
    for B in (1, 100, 1000):
        xb = signal(2_001, h, 2 * B)
        batch.append({"B": B, "ns_per_run_step": compiled_ns(op, xb) * 2})
    gl_full = next(r for r in rows if r["method"].startswith("gl-direct (compiled") and r["N"] == 20_001)
    soe_20k = next(r for r in rows if r["method"] == "soe" and r["N"] == 20_001)
    print(f"{'method':34s} {'N':>8s} {'K':>4s} {'design (ms)':>12s} {'ns/step/ch':>11s}")
    for r in rows:
        ns = r["ns_per_step_channel"]
        print(f"{r['method']:34s} {r['N']:8d} {r.get('K', ''):>4} "
              f"{1e3 * r['design_s'] if 'design_s' in r else float('nan'):12.1f} {ns if ns else float('nan'):11.1f}")
    print(f"python-loop step (2 channels): {python_step_ns:.0f} ns per call")
    for b in batch:
        print(f"batch B={b['B']:5d}: {b['ns_per_run_step']:.1f} ns per run-step (2 joints)")
    ratio = gl_full["ns_per_step_channel"] / soe_20k["ns_per_step_channel"]
    print(f"full-memory GL / soe at N = 20,001: {ratio:.1f}x")
    write("fractional", {"beta": beta, "h": h, "rows": rows, "python_step_ns": python_step_ns, "batch": batch,
                         "ratio_full_gl_vs_soe_N20001": ratio, "targets": {"soe_ns_per_step_channel": 40}})


if __name__ == "__main__":
    main()
