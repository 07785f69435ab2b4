"""Per-step cost of the URDF/MJCF paths, against one Python-level ``pinocchio.aba`` call and the
closed-form paper loop measured in the same run.

    python benchmarks/bench_robots.py [--t-final 1]

Measures (1) one closed-loop step of ``fosmc.build.run`` (controller + nominal model + plant +
checks), as the marginal cost between a run of T and one of 3T (so build and start-up do not
count): the compiled tree (URDF plant and nominal, ``plant.dynamics = "compiled"``, the
default), Pinocchio from Python (``"engine"``), MuJoCo plant with the compiled or the MuJoCo
nominal, and the paper's compiled loop; (2) one plant step alone; (3) one Python-level
``pinocchio.aba`` call on the 6-DOF model; (4) ``RealTimeController.step`` with a URDF nominal
model, compiled and from Python, for the 6- and 7-DOF (gripper locked) examples.
"""

from __future__ import annotations

import argparse
import timeit
import warnings
from pathlib import Path

import numpy as np

from common import best_of, write
from fosmc.build import build_models, build_scenario, run
from fosmc.config import load_config
from fosmc.errors import ConfigWarning

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
ARM6_URDF = {"plant.kind": "pinocchio", "plant.model": str(EXAMPLES / "arm6" / "arm6.urdf")}


def plant_step_us(cfg, steps: int = 20_000) -> float:
    _, plant, nominal = build_models(cfg)
    n = nominal.n
    q, dq = np.array(cfg.initial.q0), np.zeros(n)
    tau, td = np.zeros(n), np.zeros((3, n))
    qo, dqo = np.empty(n), np.empty(n)
    h = cfg.sim.dt

    def go():
        for _ in range(steps):
            plant.step(q, dq, tau, td, h, qo, dqo)

    return best_of(go, 3)[0] / steps * 1e6


def loop_step_us(path, over: dict, T: float) -> tuple[float, str]:
    """Marginal cost of one closed-loop step (runs of T and 3T, best of 3 each)."""
    times, engine = [], ""
    for horizon in (T, 3 * T):
        cfg = load_config(path, {**over, "sim.t_final": horizon})
        engine = run(cfg).info.engine  # warm-up: compiles, loads the model
        times.append(best_of(lambda: run(cfg), 3)[0])
    return (times[1] - times[0]) / (2 * T / cfg.sim.dt) * 1e6, engine


def aba_us(urdf: Path) -> float:
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    q, dq, tau = np.full(model.nq, 0.3), np.full(model.nv, 0.2), np.ones(model.nv)
    number = 20_000
    return min(timeit.repeat(lambda: pin.aba(model, data, q, dq, tau), number=number, repeat=5)) / number * 1e6


def realtime_us(path, over: dict, steps: int = 20_000) -> float:
    from fosmc.realtime import RealTimeController

    sc = build_scenario(load_config(path, over))
    rt = RealTimeController(sc.controller, sc.reference)
    q, dq = np.array(sc.spec.q0), np.zeros(sc.controller.n)

    def go():
        for k in range(steps):
            rt.step(k * 1e-4, q, dq)

    return best_of(go, 3)[0] / steps * 1e6


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--t-final", type=float, default=1.0)
    args = ap.parse_args()
    T = args.t_final
    warnings.simplefilter("ignore", ConfigWarning)
    arm6 = EXAMPLES / "arm6" / "config.toml"
    cases = {
        "paper compiled (closed form)": ("paper", {}),
        "arm6 URDF plant and nominal, compiled tree": (arm6, ARM6_URDF),
        "arm6 URDF plant and nominal, Pinocchio from Python": (arm6, {**ARM6_URDF, "plant.dynamics": "engine"}),
        "arm6 MuJoCo plant, compiled nominal": (arm6, {}),
        "arm6 MuJoCo plant, MuJoCo nominal": (arm6, {"plant.dynamics": "engine"}),
    }
    out = {"t_final": T, "loop_us_per_step": {}, "engine": {}, "plant_us_per_step": {}, "realtime_us": {}}
    aba = aba_us(EXAMPLES / "arm6" / "arm6.urdf")
    out["aba_us_arm6"] = aba
    print(f"one Python-level pinocchio.aba call, arm6: {aba:.2f} us")
    for label, (path, over) in cases.items():
        us, engine = loop_step_us(path, over, T)
        out["loop_us_per_step"][label], out["engine"][label] = us, engine
        print(f"{label:52s} {us:8.2f} us/step = {us / aba:5.2f} aba calls ({engine} engine)")
    base = out["loop_us_per_step"]["paper compiled (closed form)"]
    out["ratio_to_compiled"] = {k: v / base for k, v in out["loop_us_per_step"].items()}
    out["ratio_to_aba"] = {k: v / aba for k, v in out["loop_us_per_step"].items()}
    for label in list(cases)[1:]:
        path, over = cases[label]
        us = plant_step_us(load_config(path, over))
        out["plant_us_per_step"][label] = us
        print(f"plant step alone, {label:52s} {us:8.2f} us")
    rt_cases = {"arm6": (arm6, ARM6_URDF)}
    arm7 = EXAMPLES / "arm7-gripper" / "config.toml"
    if arm7.is_file():
        rt_cases["arm7 (fingers locked)"] = (arm7, {"plant.kind": "pinocchio",
                                                     "plant.model": str(EXAMPLES / "arm7-gripper" / "arm7.urdf")})
    for name, (path, over) in rt_cases.items():
        for dynamics in ("compiled", "engine"):
            us = realtime_us(path, {**over, "plant.dynamics": dynamics})
            out["realtime_us"][f"{name}, {dynamics}"] = us
            print(f"RealTimeController.step, {name}, nominal {dynamics:8s} {us:8.2f} us")
    write("robots", out)


if __name__ == "__main__":
    main()
