"""The sampled-data loop: paths agree, divergence is reported and kept, step-size warnings."""

import numpy as np
import pytest

from fosmc.config import load_config
from fosmc.controllers import AFoIFxTSM
from fosmc.disturbances import paper_disturbance
from fosmc.errors import DivergenceError, ShapeError, StepSizeWarning
from fosmc.models import TwoLinkArm
from fosmc.plants import CompiledPlant, RK4Plant
from fosmc.references import paper_reference
from fosmc.build import build_scenario, run
from loops import loop


def _paper(t_final=0.3, dt=1e-4, **kw):
    nominal = TwoLinkArm((0.4, 1.2))
    ctrl = AFoIFxTSM(nominal, control_dt=dt, horizon=t_final)
    return ctrl, dict(plant_dt=dt, t_final=t_final, q0=[0.5, 2.0], dq0=[0.0, 0.0], **kw)


def test_compiled_and_python_plants_agree_on_the_paper_scenario():
    ctrl, kw = _paper()
    true = TwoLinkArm()
    a = loop(CompiledPlant(true), ctrl, paper_reference(), paper_disturbance(), **kw)
    b = loop(RK4Plant(true), ctrl, paper_reference(), paper_disturbance(), **kw)
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.tau, b.tau, rtol=1e-9, atol=1e-9)


def test_logged_signals_are_consistent():
    ctrl, kw = _paper()
    r = loop(CompiledPlant(TwoLinkArm()), ctrl, paper_reference(), paper_disturbance(), **kw)
    K = 3001
    assert r.t.shape == (K,) and r.q.shape == (K, 2) and r.xi.shape == (K, 3)
    np.testing.assert_allclose(r.t[1] - r.t[0], 1e-4)
    np.testing.assert_array_equal(r.e1, r.q - r.qd)
    np.testing.assert_allclose(r.tau_d, paper_disturbance().evaluate(r.t))
    np.testing.assert_allclose(r.e1[0], [-0.15, 0.25])
    np.testing.assert_allclose(r.s[0], r.e2[0], rtol=1e-12)  # integrals and I^{1-beta} are 0 at t = 0
    np.testing.assert_allclose(r.e2[0], [-2.2853, 4.3373], atol=1e-3)
    assert np.all(np.diff(r.xi, axis=0) >= 0)


def test_divergence_reports_time_and_signal_and_keeps_the_partial_result():
    ctrl, kw = _paper(t_final=1.0, dt=1e-3, max_abs_torque=1e7)
    with pytest.warns(StepSizeWarning, match=r"the control period \(sim.control_dt, default sim.dt\) = 0.001 s is likely to make the sampled loop diverge"):
        with pytest.raises(DivergenceError, match=r"simulation diverged at t = [0-9.]+ s \(step \d+\): tau\[\d\] = .* exceeds the bound 1e\+07") as info:
            loop(CompiledPlant(TwoLinkArm()), ctrl, paper_reference(), paper_disturbance(), **kw)
    err = info.value
    assert 0 < err.time < 1.0 and err.signal.startswith("tau[")
    r = err.result
    assert r.status == "diverged" and r.t[-1] == pytest.approx(err.time)
    assert r.q.shape[0] == r.t.size and np.all(np.isfinite(r.q))


def test_state_bound_names_the_state():
    ctrl, kw = _paper(max_abs_state=1.9)
    with pytest.raises(DivergenceError, match=r"at t = 0.0001 s \(step 1\): q\[1\] = 2 exceeds the bound 1.9") as info:
        loop(CompiledPlant(TwoLinkArm()), ctrl, paper_reference(), paper_disturbance(), **kw)
    assert info.value.result.t.size == 2


def test_non_finite_state_is_caught():
    class NaNPlant:
        def step(self, q, dq, tau, td, h, q_out, dq_out):
            q_out[:] = q
            dq_out[:] = np.nan

    ctrl, kw = _paper()
    with pytest.raises(DivergenceError, match=r"dq\[0\] is not finite"):
        loop(NaNPlant(), ctrl, paper_reference(), paper_disturbance(), **kw)


def test_bad_shapes_and_steps():
    ctrl, kw = _paper()
    with pytest.raises(ShapeError, match=r"initial.q0 must have shape \(2,\)"):
        loop(RK4Plant(TwoLinkArm()), ctrl, paper_reference(), paper_disturbance(), **{**kw, "q0": [0.5]})
    with pytest.raises(ValueError, match=r"sim.dt = -0.1 is out of range"):
        loop(RK4Plant(TwoLinkArm()), ctrl, paper_reference(), paper_disturbance(), **{**kw, "plant_dt": -0.1})


def test_progress_is_reported():
    ctrl, kw = _paper(t_final=0.05)
    seen = []
    loop(CompiledPlant(TwoLinkArm()), ctrl, paper_reference(), paper_disturbance(), progress=seen.append, **kw)
    assert seen[0] == 0.0 and seen[-1] == 1.0 and len(seen) > 10


def test_run_from_config_records_metadata():
    cfg = load_config("paper", {"sim.t_final": 0.05})
    r = run(cfg)
    assert r.info.config["controller"]["beta"] == 0.99
    assert set(r.info.versions) >= {"fosmc", "numpy", "numba", "scipy"}
    assert r.info.t1_bound == pytest.approx(0.3378, abs=1e-4)


def test_scenario_uses_separate_nominal_and_true_models():
    sc = build_scenario(load_config("paper"))
    assert sc.true_model.masses == (0.5, 1.5)
    assert sc.controller.nominal.masses == (0.4, 1.2)
    sc2 = build_scenario(load_config("paper", {"plant.masses": [0.9, 2.7]}))
    assert sc2.true_model.masses == (0.9, 2.7) and sc2.controller.nominal.masses == (0.4, 1.2)
