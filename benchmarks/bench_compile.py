"""Compile time: the real commands from an empty numba cache, against
``python -c "import numba, matplotlib.pyplot"`` measured in the same run (ratios), and the
kernels the first run compiles, with their seconds (numba's "numba:compile" events).

    python benchmarks/bench_compile.py [--baseline OTHER_SRC] [--compare] [--warmup-all]

Sequence, each command in a new process, all with one new NUMBA_CACHE_DIR: ``fosmc run paper
--no-plots`` (everything compiles), then ``fosmc run hardware --no-plots`` (what hardware adds:
the semi-implicit law, the plant's RK4 period, the observer), then ``fosmc run paper --no-plots``
again (warm). ``--compare`` adds ``fosmc compare --quick`` from another empty cache and then warm;
``--warmup-all`` adds ``fosmc warmup --all`` from an empty cache. With ``--baseline`` the same
sequence runs for another checkout's ``src`` (e.g. a ``git worktree`` of an older commit) right
after, so both are measured on the same machine state. Pinned to one core (``taskset``, when
there is one), so a second job on the other core changes little.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import write

HERE = Path(__file__).resolve().parent
SRC = HERE.parent / "src"
TARGETS = {"cold run paper --no-plots": 8.0, "then run hardware --no-plots": 4.0}  # x import

BREAKDOWN = r"""
import json, sys
from numba.core import event
from fosmc.cli import main
with event.install_recorder("numba:compile") as rec:
    try:
        main(sys.argv[1:])
    except SystemExit:
        pass
starts, rows = {}, []
for ts, ev in rec.buffer:
    key = id(ev.data["dispatcher"]), str(ev.data["args"])
    if ev.is_start:
        starts[key] = ts
    else:
        f = ev.data["dispatcher"].py_func
        rows.append((f.__module__ + "." + f.__qualname__, ts - starts[key]))
print("BREAKDOWN " + json.dumps(rows))
"""


def _pin() -> list[str]:
    return ["taskset", "-c", "0"] if shutil.which("taskset") else []


def timed(cmd: list[str], env: dict) -> tuple[float, str]:
    t0 = time.perf_counter()
    p = subprocess.run(_pin() + cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr[-2000:]}")
    return wall, p.stdout


def sequence(src: Path, args, work: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(src), "NUMBA_CACHE_DIR": str(work / "cache")}
    cli = [sys.executable, "-m", "fosmc.cli"]
    out: dict = {}
    out["import"] = min(timed([sys.executable, "-c", "import numba, matplotlib.pyplot"], env)[0] for _ in range(3))
    wall, stdout = timed([sys.executable, "-c", BREAKDOWN, "run", "paper", "--no-plots", "--out", str(work / "p")], env)
    out["cold run paper --no-plots"] = wall
    line = next((x for x in stdout.splitlines() if x.startswith("BREAKDOWN ")), "BREAKDOWN []")
    out["compiled by the first run (s, nested compiles included)"] = dict(
        sorted(((name, round(t, 2)) for name, t in json.loads(line[len("BREAKDOWN "):])), key=lambda kv: -kv[1]))
    out["then run hardware --no-plots"] = timed(cli + ["run", "hardware", "--no-plots", "--out", str(work / "h")],
                                                env)[0]
    out["warm run paper --no-plots"] = timed(cli + ["run", "paper", "--no-plots", "--out", str(work / "p"),
                                                    "--overwrite"], env)[0]
    if args.compare:
        env2 = {**env, "NUMBA_CACHE_DIR": str(work / "cache-compare")}
        cmd = cli + ["compare", "--quick", "--out", str(work / "c")]
        out["cold compare --quick"] = timed(cmd, env2)[0]
        shutil.rmtree(work / "c")
        out["warm compare --quick"] = timed(cmd, env2)[0]
    if args.warmup_all:
        env3 = {**env, "NUMBA_CACHE_DIR": str(work / "cache-warmup")}
        out["cold warmup --all"] = timed(cli + ["warmup", "--all"], env3)[0]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--baseline", help="another checkout's src/ directory, measured right after this one")
    ap.add_argument("--compare", action="store_true", help="also fosmc compare --quick, cold and warm")
    ap.add_argument("--warmup-all", action="store_true", help="also fosmc warmup --all from an empty cache")
    args = ap.parse_args()
    results = {}
    for label, src in (("new", SRC), ("baseline", args.baseline)):
        if src is None:
            continue
        work = Path(tempfile.mkdtemp(prefix=f"fosmc-compile-{label}-"))
        try:
            results[label] = sequence(Path(src), args, work)
        finally:
            shutil.rmtree(work, ignore_errors=True)
    imp = results["new"]["import"]
    print(f"import numba, matplotlib.pyplot: {imp:.2f} s")
    for name, value in results["new"].items():
        if isinstance(value, dict) or name == "import":
            continue
        base = results.get("baseline", {}).get(name)
        target = f"   target <= {TARGETS[name]}x" if name in TARGETS else ""
        vs = f"   baseline {base:6.1f} s ({value / base:.2f}x)" if base else ""
        print(f"{name:32s} {value:6.1f} s = {value / imp:5.1f}x import{vs}{target}")
    if "cold compare --quick" in results["new"]:
        r = results["new"]
        print(f"compare --quick cold / warm: {r['cold compare --quick'] / r['warm compare --quick']:.2f}   target <= 2")
    print("compiled by the first run (s, nested compiles included):")
    for name, t in list(results["new"]["compiled by the first run (s, nested compiles included)"].items())[:12]:
        print(f"  {t:6.2f}  {name}")
    write("compile", {"results": results, "targets_x_import": TARGETS, "baseline_src": args.baseline})


if __name__ == "__main__":
    main()
