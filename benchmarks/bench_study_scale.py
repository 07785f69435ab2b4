"""Studies at scale through the real command (`fosmc sweep`, local worker processes):

* ``--case short``: 20,000 runs of 0.2 s (the robustness study: +-30 % mass and inertia, a
  payload draw, AFoIFxTSM and AFTFOSMC) timed for this checkout and, with ``--baseline SRC``,
  for another checkout's ``src`` right after it (the same study file: it sets sim.t_final in
  study.set, which every fosmc reads).
* ``--case overhead``: a run's wall time in-process (``fosmc.many.execute``) against its loop,
  for 0.2 s and 0.01 s runs, this checkout and ``--baseline`` alternately.
* ``--case scale``: ``--runs`` runs of 0.01 s (101 steps: the per-run overhead is nearly all of a
  run) with ``--no-compact``, so the table's parts date its rows: rows/s over the first and the
  last tenth of the rows, the main process's RSS sampled every half second, the flush time (the
  parts' write times are in the JSON). ``--kill-at-half`` sends SIGKILL to the study (its whole
  process group) once half the rows are on disk, runs the same command again to the end and
  checks the table: as many rows as runs, every run id once. The per-run overhead is the
  study's wall time per run on its workers against the loop time of the same runs (measured in
  this process on a sample of them).

    python benchmarks/bench_study_scale.py --case short [--baseline ../b7a71bf/src]
    python benchmarks/bench_study_scale.py --case scale --runs 100000
    python benchmarks/bench_study_scale.py --case scale --runs 1000000 --kill-at-half
    python benchmarks/bench_study_scale.py --case scale --runs 100000 --scheduler local-cluster
    python benchmarks/bench_study_scale.py --case overhead [--baseline ../b7a71bf/src]

Each case writes JSON (benchmarks/out/study_scale_<case>.json).
"""

from __future__ import annotations

import argparse
import itertools
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import write

SRC = Path(__file__).resolve().parents[1] / "src"

STUDY = """[study]
name = "{name}"
description = "robustness draws at a short horizon (benchmarks/bench_study_scale.py)"
base = "paper"
n = {n}
seed = 0
[study.set]
"uncertainty.mass" = 0.3
"uncertainty.inertia" = 0.3
"uncertainty.payload_com" = [1.0, 0.0, 0.0]
"sim.t_final" = {t_final}
[study.grid]
"controller.kind" = ["afoifxtsm", "aftfosmc"]
[study.random]
"uncertainty.seed" = {{ integers = [0, 1000000000] }}
"uncertainty.payload_mass" = {{ uniform = [0.0, 0.5] }}
"""


def study_file(folder: Path, name: str, runs: int, t_final: float) -> Path:
    path = folder / f"{name}.toml"
    path.write_text(STUDY.format(name=name, n=runs // 2, t_final=t_final))
    return path


def sweep_command(study: Path, out: Path, workers: int, *extra: str) -> list[str]:
    return [sys.executable, "-m", "fosmc.cli", "sweep", str(study), "--out", str(out), "--workers", str(workers),
            *extra]


def environment(src: Path) -> dict:
    return {**os.environ, "PYTHONPATH": str(src)}


def rss_mb(pid: int) -> float | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None


class Parts:
    """The rows on disk of a study left as parts, read once per new part (its row count and
    its write time)."""

    def __init__(self, table: Path):
        self.table, self.seen, self.rows = table, {}, 0

    def poll(self) -> int:
        import pyarrow.parquet as pq

        if self.table.is_dir():
            for part in sorted(self.table.glob("part-*.parquet")):
                if part.name not in self.seen:
                    try:
                        n = pq.read_metadata(part).num_rows
                    except OSError:
                        continue  # being renamed into place
                    self.seen[part.name] = (part.stat().st_mtime, n)
                    self.rows += n
        return self.rows


def watch(cmd: list[str], env: dict, table: Path, *, kill_at: int | None = None,
          every: float = 0.5) -> dict:
    """Run ``cmd`` in its own process group, sampling its RSS and the table's rows; SIGKILL the
    group once ``kill_at`` rows are on disk."""
    parts = Parts(table)
    t0 = time.time()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    samples, killed = [], False
    while proc.poll() is None:
        time.sleep(every)
        rows, rss = parts.poll(), rss_mb(proc.pid)
        if rss is not None:
            samples.append((time.time() - t0, rss, rows))
        if kill_at is not None and rows >= kill_at:
            os.killpg(proc.pid, signal.SIGKILL)
            killed = True
            break
    out, err = proc.communicate()
    parts.poll()
    return {"wall_s": time.time() - t0, "returncode": proc.returncode, "killed": killed, "samples": samples,
            "parts": dict(parts.seen), "stdout": out[-2000:], "stderr": err[-2000:], "start": t0}


def rate_tenths(parts: dict, start: float, total: int) -> dict:
    """Rows/s over the first tenth of the rows (from ``start``) and over the last tenth, from
    the parts' write times and row counts."""
    events = sorted(parts.values())
    times = [mtime for mtime, _ in events]
    done = list(itertools.accumulate(n for _, n in events))
    tenth = max(total // 10, 1)
    i1 = next(i for i, d in enumerate(done) if d >= tenth)
    i9 = next(i for i, d in enumerate(done) if d >= total - tenth)
    first = done[i1] / (times[i1] - start)
    last = (done[-1] - done[i9]) / (times[-1] - times[i9])
    return {"rows_per_s_first_tenth": first, "rows_per_s_last_tenth": last, "last_over_first": last / first}


def loop_seconds(study: Path, src: Path, sample: int = 200) -> dict:
    """Mean wall and loop (the compiled closed loop alone) time of ``sample`` of the study's
    runs, one after the other in a fresh process of ``src``."""
    code = f"""
import json, sys, time
import fosmc.engines.compiled as ec
from fosmc.many import Job, execute
from fosmc.sweep import iter_plan, load_study
spec = load_study({str(study)!r})
plan = iter_plan(spec)
jobs = [Job(base=spec.base, overrides=p.overrides, key=p.run_id) for p, _ in zip(plan, range({sample} + 20))]
loop = [0.0]
inner = ec.closed_loop
def timed(*a):
    t0 = time.perf_counter(); inner(*a); loop[0] += time.perf_counter() - t0
ec.closed_loop = timed
for j in jobs[:20]:
    execute(j)
loop[0] = 0.0
t0 = time.perf_counter()
for j in jobs[20:]:
    execute(j)
print(json.dumps({{"run_s": (time.perf_counter() - t0) / {sample}, "loop_s": loop[0] / {sample}}}))
"""
    res = subprocess.run([sys.executable, "-c", code], env=environment(src), capture_output=True, text=True,
                         check=True)
    import json

    return json.loads(res.stdout.strip().splitlines()[-1])


def table_check(table: Path) -> dict:
    import pyarrow.dataset as ds

    ids = ds.dataset(str(table), format="parquet").to_table(columns=["run_id"]).column("run_id")
    import pyarrow.compute as pc

    return {"rows": len(ids), "distinct_run_ids": len(pc.unique(ids))}


def warm(src: Path, folder: Path, workers: int) -> None:
    """Four runs of the study first, so no case pays numba's compilation."""
    study = study_file(folder, "warm", 4, 0.2)
    subprocess.run(sweep_command(study, folder / f"warm-{abs(hash(str(src)))}", workers), env=environment(src),
                   capture_output=True, check=True)


def case_short(args, folder: Path) -> dict:
    study = study_file(folder, "short", 20_000, 0.2)
    res = {"case": "short", "runs": 20_000, "t_final": 0.2, "workers": args.workers}
    sources = [("this", SRC)] + ([("baseline", Path(args.baseline).resolve())] if args.baseline else [])
    for label, src in sources:
        warm(src, folder, args.workers)
    for label, src in sources:  # back to back
        out = folder / f"short-{label}"
        t0 = time.perf_counter()
        proc = subprocess.run(sweep_command(study, out, args.workers), env=environment(src), capture_output=True,
                              text=True)
        wall = time.perf_counter() - t0
        if proc.returncode not in (0, 1):
            raise SystemExit(f"{label}: fosmc sweep failed:\n{proc.stderr[-3000:]}")
        res[label] = {"src": str(src), "wall_s": wall, **table_check(out / "results.parquet")}
        print(f"{label} ({src}): 20,000 runs of 0.2 s in {wall:.1f} s ({res[label]['rows']:,} rows)")
    if args.baseline:
        res["speedup"] = res["baseline"]["wall_s"] / res["this"]["wall_s"]
        print(f"speed-up against the baseline: {res['speedup']:.2f}x (target: 20,000 runs in <= 30 s)")
    res["targets"] = {"wall_s": 30.0}
    return res


def case_scale(args, folder: Path) -> dict:
    study = study_file(folder, "scale", args.runs, 0.01)
    out = folder / "scale"
    warm(SRC, folder, args.workers)
    cmd = sweep_command(study, out, args.workers, "--no-compact", "--yes",
                        *(("--scheduler", args.scheduler) if args.scheduler else ()))
    table = out / "results.parquet"
    legs = [watch(cmd, environment(SRC), table, kill_at=args.runs // 2 if args.kill_at_half else None)]
    if args.kill_at_half:
        print(f"killed (SIGKILL) with {sum(n for _, n in legs[0]['parts'].values()):,} rows on disk after "
              f"{legs[0]['wall_s']:.0f} s; running it again")
        legs.append(watch(cmd, environment(SRC), table))
    check = table_check(table)
    parts = {}
    for leg in legs:
        parts.update(leg["parts"])
    rates = rate_tenths(parts, legs[0]["start"], args.runs)
    flushes = [line for leg in legs for line in leg["stdout"].splitlines() if "flushes" in line]
    rss = [s[1] for leg in legs for s in leg["samples"]]
    wall = sum(leg["wall_s"] for leg in legs)
    timing = loop_seconds(study, SRC)
    per_run = wall * args.workers / args.runs
    res = {"case": "scale", "runs": args.runs, "t_final": 0.01, "workers": args.workers, "scheduler": args.scheduler,
           "killed_at_half": args.kill_at_half, "wall_s": wall, "legs_wall_s": [leg["wall_s"] for leg in legs],
           "rss_mb_max": max(rss), "rss_mb_first": rss[0], "rss_mb_samples": [s for leg in legs for s in leg["samples"]],
           **rates, **check, "worker_s_per_run": per_run, "in_process_run_s": timing["run_s"],
           "loop_s": timing["loop_s"], "overhead_s_per_run": per_run - timing["loop_s"],
           "parts": len(parts), "flush_lines": flushes,
           "targets": {"rss_mb_max": 300.0, "last_over_first": 0.9, "rows": args.runs, "distinct_run_ids": args.runs}}
    print(f"{args.runs:,} runs of 0.01 s on {args.workers} workers: {wall:.0f} s"
          f"{' (killed at half, then resumed)' if args.kill_at_half else ''}; {check['rows']:,} rows, "
          f"{check['distinct_run_ids']:,} distinct run ids; main-process RSS {rss[0]:.0f} -> max {max(rss):.0f} MB; "
          f"rows/s {rates['rows_per_s_first_tenth']:.0f} (first tenth) -> {rates['rows_per_s_last_tenth']:.0f} "
          f"(last tenth), {rates['last_over_first']:.2f}; {len(parts)} parts")
    for line in flushes:
        print(f"  fosmc sweep: {line}")
    print(f"per run on a worker {per_run * 1e3:.2f} ms, of which the loop {timing['loop_s'] * 1e3:.3f} ms "
          f"(in-process run {timing['run_s'] * 1e3:.2f} ms): overhead {(per_run - timing['loop_s']) * 1e3:.2f} ms")
    return res


def case_overhead(args, folder: Path) -> dict:
    """A run's wall time in-process against its loop, for 0.2 s and 0.01 s runs of the study,
    this checkout and the baseline alternately (three rounds, the best of each)."""
    res = {"case": "overhead"}
    sources = [("this", SRC)] + ([("baseline", Path(args.baseline).resolve())] if args.baseline else [])
    for t_final in (0.2, 0.01):
        study = study_file(folder, f"overhead-{t_final}", 2000, t_final)
        best: dict = {}
        for _ in range(3):
            for label, src in sources:
                got = loop_seconds(study, src)
                if label not in best or got["run_s"] < best[label]["run_s"]:
                    best[label] = got
        res[str(t_final)] = best
        for label, got in best.items():
            print(f"{label}: a {t_final:g} s run {got['run_s'] * 1e3:.2f} ms in-process, of which the loop "
                  f"{got['loop_s'] * 1e3:.3f} ms: overhead {(got['run_s'] - got['loop_s']) * 1e3:.2f} ms")
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", choices=("short", "scale", "overhead"), required=True)
    ap.add_argument("--runs", type=int, default=100_000, help="scale: runs (even)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--kill-at-half", action="store_true", help="scale: SIGKILL at half, then resume")
    ap.add_argument("--baseline", default=None, help="short: another checkout's src, timed right after")
    ap.add_argument("--scheduler", default=None, help="scale: a Dask scheduler address or 'local-cluster' (the "
                    "RSS sampled is the client's, with a local cluster's scheduler in it)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="fosmc-scale-") as tmp:
        case = {"short": case_short, "scale": case_scale, "overhead": case_overhead}[args.case]
        res = case(args, Path(tmp))
    write(f"study_scale_{args.case}{'_dask' if args.scheduler else ''}", res)


if __name__ == "__main__":
    main()
