"""Per-step cost of the semi-implicit discretisation against the explicit law it replaces, all
measured in this run.

* law step: the law's kernel alone, called by address from a compiled driver on the samples
  of a logged closed-loop run (so the reaching regimes are those of a real run); the inputs
  (measured state, reference, nominal M0 and b0) are copied in per step for both laws alike;
* whole run: the compiled paper run (h = 1e-4 s, 100,001 samples) and the hardware config
  (1 kHz control, plant at 1e-4 s, sensor and torque box).

Target: implicit law step <= 1.3x the explicit one.

    python benchmarks/bench_implicit.py
"""

from __future__ import annotations

import numpy as np

from common import best_of, write
from fosmc._jit import call_law, kernel
from fosmc.build import build_scenario
from fosmc.config import load_config
from fosmc.controllers.layout import IO
from fosmc.simulate import simulate


@kernel
def drive(law, P, L, S, X, inputs):
    """The law's step on every row of ``inputs`` (X's input part, row by row)."""
    m = inputs.shape[1]
    acc = 0.0
    for k in range(inputs.shape[0]):
        for j in range(m):
            X[j] = inputs[k, j]
        call_law(law, P, L, S, X)
        acc += X[m]  # the first torque, so the calls are not dead code
    return acc


def logged_inputs(overrides: dict) -> np.ndarray:
    """X's input part [q, dq, qd, dqd, ddqd, M0, b0] at every sample of one closed-loop run."""
    sc = build_scenario(load_config("paper", overrides))
    r = simulate(sc)
    n = sc.controller.n
    _, _, ddqd = sc.reference.evaluate(r.t)
    rows = np.empty((r.t.size, IO.offset("tau", n)))  # the slots before tau: what the loop writes
    X = np.zeros(IO.size(n))
    x = IO.views(X, n)
    for k in range(r.t.size):
        x["q"][:], x["dq"][:], x["qd"][:], x["dqd"][:], x["ddqd"][:] = r.q[k], r.dq[k], r.qd[k], r.dqd[k], ddqd[k]
        sc.controller.nominal.mass_and_bias(x["q"], x["dq"], x["M0"], x["b0"])
        rows[k] = X[: rows.shape[1]]
    return rows


def law_step_ns(overrides: dict, inputs: np.ndarray, repeat: int = 7) -> float:
    c = build_scenario(load_config("paper", {**overrides, "sim.t_final": 1.0})).controller
    X = np.zeros(IO.size(c.n))

    def go():
        drive(c.handle, c.P, c.L, c.init_state().S, X, inputs)

    t_min, _ = best_of(go, repeat)
    return t_min / inputs.shape[0] * 1e9


def run_s(name: str, overrides: dict, repeat: int = 5) -> float:
    sc = build_scenario(load_config(name, overrides))
    return best_of(lambda: simulate(sc), repeat)[0]


def main() -> None:
    out = {"law_step_ns": {}, "ratio": {}, "run_s": {}}
    for kind in ("afoifxtsm", "aftfosmc"):
        for h, label in ((1e-4, "h=1e-4"), (1e-3, "h=1e-3, 40 N m")):
            base = {"controller.kind": kind, "sim.control_dt": h, "sim.t_final": 10.0}
            if h > 1e-4:
                base["actuator.torque_limit"] = 40.0
            # the explicit law diverges at 1 kHz: both laws are timed on the implicit law's trajectory
            inputs = logged_inputs({**base, "controller.discretization": "implicit"})
            ex = law_step_ns(base, inputs)
            im = law_step_ns({**base, "controller.discretization": "implicit"}, inputs)
            key = f"{kind} {label}"
            out["law_step_ns"][key] = {"explicit": ex, "implicit": im}
            out["ratio"][key] = im / ex
            print(f"{key:28s} law step: explicit {ex:6.1f} ns, implicit {im:6.1f} ns, ratio {im / ex:.2f}")
    for name, over in (("paper", {}), ("paper", {"controller.discretization": "implicit"}), ("hardware", {})):
        key = name + (" implicit" if over else "")
        out["run_s"][key] = run_s(name, over)
        print(f"{key:28s} whole run: {out['run_s'][key]:.4f} s")
    out["targets"] = {"ratio": 1.3}
    write("implicit", out)


if __name__ == "__main__":
    main()
