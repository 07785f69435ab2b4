"""Two checkouts' results compared bit for bit, each case run in a fresh process with an empty
numba cache (the only comparison that means something here: see fosmc/_jit.py on compile history).

    python benchmarks/bench_bits.py BASELINE_SRC [NEW_SRC] [--cases paper-afoifxtsm hw-afoifxtsm ...]

Every case costs a cold compile (about a minute on 2 cores); all of them take about 30 minutes
per checkout. Prints the cases whose arrays differ and writes JSON.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from common import write

HERE = Path(__file__).resolve().parent
EXAMPLES = HERE.parent / "examples"
KINDS = ["afoifxtsm", "foifxtsm", "ablation", "aftfosmc", "fxtsm", "ctc", "smc", "sta", "ntsm", "asmc", "asta"]
IMPLICIT = ("afoifxtsm", "foifxtsm", "aftfosmc", "fxtsm", "sta", "asta")  # the laws with discretization = "implicit"


def cases() -> dict[str, tuple[str, dict, str]]:
    out = {f"paper-{k}": ("paper", {"controller.kind": k, "sim.t_final": 0.5}, "auto") for k in KINDS}
    for k in KINDS:
        over = {"controller.kind": k, "sim.t_final": 1.0}
        if k not in IMPLICIT:
            over["controller.discretization"] = "explicit"  # hardware's "implicit" is not theirs
        out[f"hw-{k}"] = ("hardware", over, "auto")
    out.update({
        "hw-explicit": ("hardware", {"controller.discretization": "explicit", "controller.sigma3": 0.77,
                                     "sim.t_final": 1.0, "controller.startup": "kick",
                                     "controller.box_projection": "clip"}, "auto"),
        "paper-thin": ("paper", {"sim.t_final": 1.0, "sim.log_every": 7}, "auto"),
        "hw-thin": ("hardware", {"sim.t_final": 1.0, "sim.log_every": 3}, "auto"),
        "paper-python": ("paper", {"sim.t_final": 0.05}, "python"),
        "hw-python": ("hardware", {"sim.t_final": 0.1}, "python"),
        "paper-noise": ("paper", {"sim.t_final": 0.3, "sim.noise_q": 1e-4, "sim.noise_dq": 1e-3}, "auto"),
        "paper-sub": ("paper", {"sim.t_final": 0.3, "sim.control_dt": 5e-4}, "auto"),
        "arm3": (str(EXAMPLES / "arm3" / "config.toml"), {"sim.t_final": 0.2}, "auto"),
        "arm6": (str(EXAMPLES / "arm6" / "config.toml"), {"sim.t_final": 0.1}, "auto"),
        "arm7": (str(EXAMPLES / "arm7-gripper" / "config.toml"), {"sim.t_final": 0.1}, "auto"),
    })
    return out


RUN = r"""
import json, sys, warnings
import numpy as np
warnings.simplefilter("ignore")
import fosmc
from fosmc.build import build_scenario
from fosmc.config import load_config
from fosmc.simulate import simulate
cfg, over, engine = json.loads(sys.argv[2])
try:
    r = simulate(build_scenario(load_config(cfg, over)), engine=engine)
except fosmc.DivergenceError as e:
    r = e.result
arrays = {f: np.asarray(getattr(r, f)) for f in ("t", "q", "dq", "qd", "dqd", "e1", "tau", "s", "e2", "xi", "tau_cmd")}
if r.full is not None:
    arrays.update({"full_" + f: np.asarray(getattr(r.full, f)) for f in ("t", "e1", "tau", "xi")})
np.savez(sys.argv[1], **arrays)
"""


def run_case(src: str, case: tuple, path: Path) -> str | None:
    import json

    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "PYTHONPATH": src, "NUMBA_CACHE_DIR": cache}
        p = subprocess.run([sys.executable, "-c", RUN, str(path), json.dumps(case)], env=env, capture_output=True,
                           text=True)
    return None if p.returncode == 0 else p.stderr.strip().splitlines()[-1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("baseline", help="the baseline checkout's src/ directory")
    ap.add_argument("new", nargs="?", default=str(HERE.parent / "src"))
    ap.add_argument("--cases", nargs="*", help="default: all")
    args = ap.parse_args()
    table = cases()
    chosen = args.cases or list(table)
    result = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in chosen:
            a, b = Path(tmp) / f"{name}-a.npz", Path(tmp) / f"{name}-b.npz"
            errors = [run_case(args.baseline, table[name], a), run_case(args.new, table[name], b)]
            if any(errors):
                result[name] = {"error": [e for e in errors if e]}
                print(f"{name:18s} failed: {errors}", flush=True)
                continue
            x, y = np.load(a), np.load(b)
            differ = [k for k in sorted(set(x) | set(y))
                      if k not in x or k not in y or x[k].shape != y[k].shape or x[k].tobytes() != y[k].tobytes()]
            result[name] = {"arrays": len(x), "differ": differ}
            print(f"{name:18s} {len(x):3d} arrays, {'identical' if not differ else 'DIFFER: ' + ', '.join(differ)}",
                  flush=True)
    bad = [n for n, r in result.items() if r.get("differ") or r.get("error")]
    print(f"{len(result) - len(bad)} of {len(result)} cases bit-identical")
    write("bits", {"baseline": args.baseline, "new": args.new, "cases": result})


if __name__ == "__main__":
    main()
