"""Fractional operators per the design protocol: input sin t + 0.3 e^-t + 0.01 noise (seed 0),
streaming checked against the reference before timing, JIT warmed, single thread.

    NUMBA_NUM_THREADS=1 python benchmarks/bench_fractional.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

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


def window_errors(h: float = 1e-3, T: float = 10.0, beta: float = 0.9) -> list[dict]:
    """gl-window's error against the exact RL operators on the operator tests' signals (1, t,
    t^2, e^-t, sin t, sin 10t; tests/exact.py: closed forms and Mittag-Leffler values), the
    largest error relative to max |exact| over t in [T/2, T], per window; ``None`` is gl-direct
    (the whole memory)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from exact import SIGNALS, check_indices, exact
    from exact import signal as test_signal

    t = np.arange(int(round(T / h)) + 1) * h
    X = np.column_stack([test_signal(name, t) for name in SIGNALS])
    rows = []
    for kind, order, fn in (("D", beta, fr.derivative), ("I", 1 - beta, fr.integral)):
        for memory in (0.01, 0.1, 1.0, 5.0, None):
            kw = {"method": "gl-direct"} if memory is None else {"method": "gl-window", "memory": memory}
            got = fn(X, order, h, **kw)
            row = {"operator": kind, "beta": beta, "memory_s": memory}
            for j, name in enumerate(SIGNALS):
                idx = check_indices(t, name)
                idx = idx[t[idx] >= T / 2]
                ex = exact(name, kind, order, t[idx])
                row[name] = float(np.max(np.abs(got[idx, j] - ex)) / np.max(np.abs(ex)))
            rows.append(row)
    return rows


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
    # the short memory: O(N) per step whatever the run's length
    x = signal(20_001, h)
    for memory in (0.01, 0.1, 1.0):
        op = fr.design(beta, h, 2.0, method="gl-window", memory=memory)
        rows.append({"method": f"gl-window ({memory:g} s)", "N": 20_001, "K": int(op.params[2]),
                     "ns_per_step_channel": compiled_ns(op, x)})
    windows = window_errors()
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
    names = [k for k in windows[0] if k not in ("operator", "beta", "memory_s")]
    print("gl-window against the exact operators (beta 0.9, h = 1e-3; largest error / max |exact| over t in [5, 10] s)")
    print(f"  {'op':2s} {'window':>9s} " + " ".join(f"{name:>8s}" for name in names))
    for w in windows:
        print(f"  {w['operator']:2s} {w['memory_s'] or 'whole run':>9} " + " ".join(f"{w[k]:8.1e}" for k in names))
    write("fractional", {"beta": beta, "h": h, "rows": rows, "python_step_ns": python_step_ns, "batch": batch,
                         "window_errors": windows,
                         "ratio_full_gl_vs_soe_N20001": ratio, "targets": {"soe_ns_per_step_channel": 40}})


if __name__ == "__main__":
    main()
