"""The compiled closed loop against the Python path (same kernels, same order of operations)."""

import numpy as np
import pytest

from fosmc.config import load_config
from fosmc.errors import DivergenceError
from fosmc.plants import RK4Plant
from fosmc.result import SIGNALS
from fosmc.build import build_scenario
from loops import loop


def _run(overrides, engine, plant=None, **kw):
    cfg = load_config("paper", {"sim.t_final": 0.3, **overrides})
    sc = build_scenario(cfg)
    return loop(plant or sc.plant, sc.controller, sc.reference, sc.disturbance, plant_dt=cfg.sim.dt,
                    t_final=cfg.sim.t_final, q0=cfg.initial.q0, dq0=cfg.initial.dq0, engine=engine, **kw)


@pytest.mark.parametrize("overrides", [
    {}, {"controller.kind": "aftfosmc"}, {"controller.kind": "foifxtsm"}, {"controller.kind": "ablation"},
    {"controller.fractional_method": "gl"}, {"controller.fractional_method": "oustaloup"},
    {"controller.caputo": True}, {"controller.switching": "tanh", "controller.boundary_layer": 0.01},
], ids=["afoifxtsm", "aftfosmc", "foifxtsm", "ablation", "gl", "oustaloup", "caputo", "tanh"])
def test_compiled_loop_equals_python_loop(overrides):
    a = _run(overrides, "compiled")
    b = _run(overrides, "python")
    assert a.info.engine == "compiled" and b.info.engine == "python"
    for name in SIGNALS:
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-12, atol=1e-12, err_msg=name)


def test_compiled_loop_divergence_matches_python_loop():
    kw = {"max_abs_state": 1.9}
    errs = []
    for engine in ("compiled", "python"):
        with pytest.raises(DivergenceError) as info:
            _run({}, engine, **kw)
        errs.append(info.value)
    assert str(errs[0]) == str(errs[1])
    np.testing.assert_array_equal(errs[0].result.q, errs[1].result.q)


def test_compiled_engine_needs_a_compiled_plant():
    sc = build_scenario(load_config("paper"))
    with pytest.raises(ValueError, match=r"engine = 'compiled' .*the plant \(RK4Plant\) is stepped from Python"):
        _run({}, "compiled", plant=RK4Plant(sc.true_model))
    with pytest.raises(ValueError, match="engine = 'jit' is not one of"):
        _run({}, "jit")


def test_partial_result_records_its_engine():
    for engine in ("compiled", "python"):
        with pytest.raises(DivergenceError) as info:
            _run({}, engine, max_abs_state=1.9)
        assert info.value.result.info.engine == engine


def test_compiled_kernels_match_the_same_code_interpreted():
    """NUMBA_DISABLE_JIT=1 runs every kernel as plain Python: compilation flags
    (no refcounting runtime, reassociation in the mode sums) must not change the results."""
    import json
    import os
    import subprocess
    import sys

    code = (
        "import json; from fosmc.config import load_config; from fosmc.build import run; "
        "r = run(load_config('paper', {'sim.t_final': 0.03})); print(json.dumps([r.q.tolist(), r.tau.tolist()]))"
    )
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True, text=True)
    q_int, tau_int = (np.array(a) for a in json.loads(out.stdout.strip().splitlines()[-1]))
    r = _run({"sim.t_final": 0.03}, "compiled")
    np.testing.assert_allclose(r.q, q_int, rtol=0, atol=1e-13)
    # the torque at switching instants amplifies last-bit differences (sign and s^[gamma1] near s = 0)
    np.testing.assert_allclose(r.tau, tau_int, rtol=1e-8, atol=1e-9)


def test_a_state_stop_holds_the_controller_signals_of_the_sample_before():
    """A run stopped by its state at sample k never reached the law there: its torque, s, e2, xi
    (and the estimate) at k are those of k - 1 in every engine and with thinned logs, whatever
    memory earlier runs left behind (they were never written, and changed with the process's
    history)."""
    from fosmc.build import run

    overrides = {"uncertainty.mass": 0.3, "uncertainty.inertia": 0.3, "uncertainty.payload_com": [1.0, 0.0, 0.0],
                 "sim.t_final": 0.3, "uncertainty.seed": 716708866, "uncertainty.payload_mass": 0.42932096608295217}

    def stopped(extra=None, engine="auto"):
        with pytest.raises(DivergenceError) as info:
            run(load_config("paper", {**overrides, **(extra or {})}), engine=engine)
        assert ": dq[" in str(info.value) or ": q[" in str(info.value)  # the state's bound, not the law's output
        return info.value.result

    first = stopped()
    for name in ("tau", "s", "e2", "xi"):
        x = getattr(first, name)
        np.testing.assert_array_equal(x[-1], x[-2], err_msg=name)
    run(load_config("paper", {"sim.t_final": 0.05}))  # leaves its own numbers in freed memory
    again, python = stopped(), stopped(engine="python")
    thinned = stopped({"sim.log_every": 7})
    for name in ("tau", "s", "e2", "xi", "q", "dq"):
        np.testing.assert_array_equal(getattr(again, name), getattr(first, name), err_msg=name)
        np.testing.assert_array_equal(getattr(python, name), getattr(first, name), err_msg=name)
        np.testing.assert_array_equal(getattr(thinned, name)[-1], getattr(first, name)[-1], err_msg=name)
    hw = {"sensor.velocity": "none", "estimator.kind": "difference", "sim.max_abs_state": 3.0}  # stops at step 1
    with_estimate = stopped(hw)
    for name in ("q_hat", "dq_hat", "tau"):
        x = getattr(with_estimate, name)
        np.testing.assert_array_equal(x[-1], x[-2], err_msg=name)
