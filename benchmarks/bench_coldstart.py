"""`fosmc run paper` in a new process with a warm compilation cache (wall time, 3 repeats).

    python benchmarks/bench_coldstart.py
"""

from __future__ import annotations

import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import write


def main() -> None:
    fosmc = shutil.which("fosmc") or str(Path(sys.executable).parent / "fosmc")
    out = Path(tempfile.mkdtemp())
    cmd = [fosmc, "run", "paper", "--out", str(out / "r"), "--no-plots"]
    subprocess.run(cmd, check=True, capture_output=True)  # warm the on-disk cache
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        times.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import fosmc.runner"], check=True)
    import_s = time.perf_counter() - t0
    shutil.rmtree(out)
    print(f"fosmc run paper --no-plots, new process, warm cache: min {min(times):.2f} s, "
          f"median {statistics.median(times):.2f} s (python -c 'import fosmc.runner': {import_s:.2f} s)")
    child_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    write("coldstart", {"command": " ".join(cmd[1:]), "wall_s": times, "min_s": min(times), "import_s": import_s,
                        "child_peak_rss_mb": child_mb,
                        "targets": {"wall_s": 3.0}})


if __name__ == "__main__":
    main()
