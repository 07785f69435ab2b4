"""Run every benchmark, each in its own process (so peak memory is per benchmark).

    python benchmarks/run_all.py [--quick]
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).parent


def main() -> None:
    quick = "--quick" in sys.argv
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    jobs = [["bench_fractional.py"], ["bench_paper.py"] + (["--skip-slow"] if quick else []),
            ["bench_realtime.py"], ["bench_c.py"], ["bench_implicit.py"], ["bench_robots.py"], ["bench_sweep.py"] + (["--n", "50"] if quick else []), ["bench_montecarlo.py"] + (["--n", "100"] if quick else []), ["bench_coldstart.py"], ["bench_compile.py"],
            ["bench_study_table.py"] + (["--rows", "100000", "--old-rows", "20000"] if quick else []),
            ["bench_study_scale.py", "--case", "short"],
            ["bench_study_scale.py", "--case", "scale", "--runs", "20000" if quick else "100000"]]
    for job in jobs:
        print(f"\n=== {job[0]} ===", flush=True)
        subprocess.run([sys.executable, str(HERE / job[0]), *job[1:]], check=True, env=env, cwd=HERE)
    print("\npeak memory (MB):", {p.stem: round(json.loads(p.read_text())["peak_rss_mb"]) for p in sorted((HERE / "out").glob("*.json"))})


if __name__ == "__main__":
    main()
