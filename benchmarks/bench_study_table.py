"""The study table's flush cost as the table grows: today's append-only parts against the
rewrite-everything table of 0c5cdae (``fosmc.sweep._write`` of every row so far), on synthetic
rows shaped like a study's (run_id, identity, status, message, two overridden keys, 12 metrics).

    python benchmarks/bench_study_table.py [--rows 1000000] [--flush 2000] [--old-rows 100000]

A flush adds ``--flush`` rows (about 2 s of a fast study on 2 cores). Prints the mean flush time
over the first and the last tenth of the flushes, the merge at the end and, for the parts, the
time to read the run_id column back (what a resume reads); the old table is measured up to
``--old-rows`` rows only (its flush grows with the table). Peak RSS in the JSON is this
process's, which holds one flush's rows at a time.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from common import peak_rss_mb, write
from fosmc import studytable
from fosmc.sweep import _write

METRICS = ["e_rms_1", "e_rms_2", "sum_rms", "settling_time_1", "settling_time_2", "tau_peak_1", "tau_peak_2",
           "xi_final_1", "xi_final_2", "xi_final_3", "chattering_1", "chattering_2"]


def rows(k0: int, k: int, rng) -> list[dict]:
    out = []
    for i in range(k0, k0 + k):
        row = {"study": "scale", "study_hash": "0123456789ab", "run_id": f"{i * 2654435761 % 2**64:016x}",
               "status": "ok", "message": None, "warnings": "", "controller.sigma4": float(rng.uniform(1, 100)),
               "uncertainty.seed": int(i)}
        row.update({m: float(v) for m, v in zip(METRICS, rng.random(len(METRICS)))})
        row["wall_time"] = float(rng.random())
        out.append(row)
    return out


def tenths(times: list[float]) -> tuple[float, float]:
    t = max(len(times) // 10, 1)
    return statistics.mean(times[:t]), statistics.mean(times[-t:])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--flush", type=int, default=2000)
    ap.add_argument("--old-rows", type=int, default=100_000)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    work = Path(tempfile.mkdtemp(prefix="fosmc-table-"))
    res: dict = {"rows": args.rows, "flush_rows": args.flush, "old_rows": args.old_rows}

    path, new_times = work / "results.parquet", []
    for k0 in range(0, args.rows, args.flush):
        batch = pd.DataFrame(rows(k0, min(args.flush, args.rows - k0), rng))
        t0 = time.perf_counter()
        studytable.append(path, batch)
        new_times.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    ids = studytable.RunIds(studytable.column_parts(path, "run_id"))
    read_ids = time.perf_counter() - t0
    t0 = time.perf_counter()
    studytable.compact(path)
    merge = time.perf_counter() - t0
    first, last = tenths(new_times)
    res["parts"] = {"flush_s_first_tenth": first, "flush_s_last_tenth": last, "flushes": len(new_times),
                    "read_run_ids_s": read_ids, "merge_s": merge, "ids": len(ids), "file_mb": path.stat().st_size / 2**20}
    print(f"parts, {args.rows:,} rows in flushes of {args.flush:,}: flush {first * 1e3:.1f} ms (first tenth) -> "
          f"{last * 1e3:.1f} ms (last tenth); resume reads {len(ids):,} run ids in {read_ids:.2f} s; merge "
          f"{merge:.1f} s ({res['parts']['file_mb']:.0f} MB)")

    old_path, old_times, kept = work / "old.parquet", [], []
    for k0 in range(0, args.old_rows, args.flush):
        kept.extend(rows(k0, min(args.flush, args.old_rows - k0), rng))
        t0 = time.perf_counter()
        _write(kept, None, old_path)  # what _Table.flush did: every row so far, rewritten
        old_times.append(time.perf_counter() - t0)
    first_o, last_o = tenths(old_times)
    res["rewrite"] = {"flush_s_first_tenth": first_o, "flush_s_last_tenth": last_o, "flushes": len(old_times)}
    print(f"rewrite (0c5cdae), {args.old_rows:,} rows: flush {first_o * 1e3:.1f} ms (first tenth) -> "
          f"{last_o * 1e3:.1f} ms (last tenth); at {args.old_rows:,} rows the parts flush in "
          f"{new_times[min(len(new_times), len(old_times)) - 1] * 1e3:.1f} ms")
    res["peak_rss_mb_this_process"] = peak_rss_mb()
    write("study_table", res)


if __name__ == "__main__":
    main()
