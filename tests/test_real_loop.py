"""The real loop, first part: the controller's own period (sim.control_dt, the torque held over
it while the plant integrates several steps) and the actuator's torque box
(actuator.torque_limit, the command logged as tau_cmd), in every engine."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from extras import require
from fosmc.build import build_scenario, run
from fosmc.config import load_config
from fosmc.errors import ConfigError, DivergenceError
from fosmc.models.base import forward_dynamics
from fosmc.outputs import run_summary
from fosmc.realtime import RealTimeController
from fosmc.result import Result
from fosmc.simulate import simulate

SIGNALS = ("t", "q", "dq", "qd", "dqd", "e1", "tau", "tau_cmd", "tau_d", "s", "e2", "xi")
AFT = {"controller.kind": "aftfosmc"}


def _equal(a, b, names=SIGNALS):
    for name in names:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_the_defaults_are_the_ideal_loop_bit_for_bit():
    base = load_config("paper", {"sim.t_final": 1.0})
    ideal = run(base)
    _equal(ideal, run(base.with_overrides({"sim.control_dt": 1e-4})))
    huge = run(base.with_overrides({"actuator.torque_limit": 1e300}))
    _equal(ideal, huge)
    assert ideal.tau_cmd is ideal.tau and run_summary(ideal, base)["saturation_fraction"] == [0.0, 0.0]


def _reference_loop(cfg, m: int, limit: float):
    """An independent loop: the law through RealTimeController at t_k = k h, the plant by numpy
    RK4 on the model's forward dynamics, m steps of h/m with tau_k held and tau_d at each
    step's stage times (the paper disturbance), the command clipped to the box."""
    sc = build_scenario(cfg)
    rt = RealTimeController(sc.controller, sc.reference, torque_limit=limit)
    model, dist = sc.true_model, sc.disturbance
    h, N = cfg.sim.control_dt, round(cfg.sim.t_final / cfg.sim.control_dt)
    hp = h / m
    q, dq = np.array(cfg.initial.q0, float), np.array(cfg.initial.dq0, float)
    qs, taus, cmds = [q.copy()], [], []
    for k in range(N + 1):
        tau = rt.step(k * h, q, dq).copy()
        taus.append(tau)
        cmds.append(rt.tau_cmd)
        if k == N:
            break
        for j in range(m):
            t0 = (k * m + j) * hp
            d = lambda t: dist.evaluate(np.array([t]))[0]  # noqa: E731
            f = lambda x, v, t: (v, forward_dynamics(model, x, v, tau + d(t)))  # noqa: E731
            k1 = f(q, dq, t0)
            k2 = f(q + hp / 2 * k1[0], dq + hp / 2 * k1[1], t0 + hp / 2)
            k3 = f(q + hp / 2 * k2[0], dq + hp / 2 * k2[1], t0 + hp / 2)
            k4 = f(q + hp * k3[0], dq + hp * k3[1], t0 + hp)
            q = q + hp / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            dq = dq + hp / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        qs.append(q.copy())
    return np.array(qs), np.array(taus), np.array(cmds)


@pytest.mark.parametrize(("m", "limit"), [(5, np.inf), (10, 30.0)])
def test_control_period_and_torque_box_match_an_independent_loop(m, limit):
    over = {**AFT, "sim.t_final": 0.3, "sim.control_dt": m * 1e-4}
    if np.isfinite(limit):
        over["actuator.torque_limit"] = limit
    cfg = load_config("paper", over)
    r = run(cfg)
    q, tau, cmd = _reference_loop(cfg, m, limit)
    assert r.t.size == round(0.3 / (m * 1e-4)) + 1 and r.t[1] == pytest.approx(m * 1e-4)
    np.testing.assert_allclose(r.q, q, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(r.tau, tau, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(r.tau_cmd, cmd, rtol=1e-7, atol=1e-9)
    assert np.all(np.abs(r.tau) <= limit)
    if np.isfinite(limit):
        assert np.any(np.abs(r.tau_cmd) > limit)  # the box acted


@pytest.mark.parametrize("over", [
    {**AFT, "sim.control_dt": 5e-4},
    {**AFT, "actuator.torque_limit": [30.0, 25.0]},
    {**AFT, "sim.control_dt": 4e-4, "actuator.torque_limit": 30.0, "disturbance.hold": "step", "sim.noise_q": 1e-5},
    {"sim.control_dt": 2e-4, "actuator.torque_limit": 200.0},
])
def test_both_engines_give_the_same_bits(over):
    cfg = load_config("paper", {"sim.t_final": 1.0, **over})
    _equal(run(cfg, engine="compiled"), run(cfg, engine="python"))


def test_thinned_logs_with_a_control_period():
    cfg = load_config("paper", {**AFT, "sim.t_final": 2.0, "sim.control_dt": 4e-4, "actuator.torque_limit": 30.0})
    full, thin_cfg = run(cfg), cfg.with_overrides({"sim.log_every": 7})
    r = run(thin_cfg)
    idx = np.unique(np.r_[np.arange(0, full.t.size, 7), full.t.size - 1])
    for name in SIGNALS:
        np.testing.assert_array_equal(getattr(r, name), getattr(full, name)[idx], err_msg=name)
    assert run_summary(r, thin_cfg) == run_summary(full, cfg)


def test_saturation_metrics_and_the_saved_command(tmp_path):
    cfg = load_config("paper", {**AFT, "sim.t_final": 2.0, "actuator.torque_limit": [30.0, 25.0]})
    r = run(cfg)
    s = run_summary(r, cfg)
    clipped = np.abs(r.tau_cmd) > np.array([30.0, 25.0])
    np.testing.assert_array_equal(s["saturation_fraction"], clipped.mean(axis=0))
    np.testing.assert_array_equal(s["tau_cmd_peak"], np.abs(r.tau_cmd).max(axis=0))
    assert s["tau_peak"] == [30.0, 25.0] and min(s["saturation_fraction"]) > 0
    back = Result.load(r.save(tmp_path / "r"))
    np.testing.assert_array_equal(back.tau_cmd, r.tau_cmd)
    plain = run(load_config("paper", {"sim.t_final": 0.2}))
    with np.load(plain.save(tmp_path / "p") / "result.npz") as data:
        assert "tau_cmd" not in data.files  # nothing clipped: tau_cmd is tau
    np.testing.assert_array_equal(Result.load(tmp_path / "p").tau_cmd, plain.tau)


def test_the_explicit_law_fails_where_the_baseline_survives():
    """The issue's measurements, reproduced by the library itself."""
    warnings.simplefilter("ignore")
    with pytest.raises(DivergenceError, match=r"at t = 0.06\d* s"):
        run(load_config("paper", {"sim.control_dt": 1e-3, "sim.t_final": 0.5}))
    r = run(load_config("paper", {**AFT, "sim.control_dt": 1e-3, "sim.t_final": 3.0}))
    assert np.abs(r.e1[r.t >= 2.0]).max() < 1e-2


def test_realtime_controller_applies_the_box():
    sc = build_scenario(load_config("paper"))
    rt = RealTimeController(sc.controller, sc.reference, torque_limit=[30.0, 25.0])
    tau = rt.step(0.0, np.array([0.5, 2.0]), np.zeros(2))
    assert np.all(np.abs(tau) <= [30.0, 25.0]) and np.all(np.abs(rt.tau_cmd) > [30.0, 25.0])
    np.testing.assert_array_equal(tau, np.clip(rt.tau_cmd, [-30.0, -25.0], [30.0, 25.0]))


def test_a_mujoco_plant_steps_several_times_per_control_period():
    require("mujoco")
    from pathlib import Path

    cfg = load_config(Path(__file__).parent.parent / "examples" / "arm3" / "config.toml",
                      {"sim.t_final": 0.2, "sim.control_dt": 5e-4})
    r = run(cfg)
    assert r.info.engine == "python" and r.t.size == 401 and r.t[1] == pytest.approx(5e-4)
    sc = build_scenario(cfg)
    assert sc.controller.control_dt == pytest.approx(5e-4)
    assert simulate(sc).q.shape == (401, 3)


@pytest.mark.parametrize(("over", "match"), [
    ({"sim.control_dt": 1.5e-4}, "sim.control_dt = 0.00015 must be an integer multiple of sim.dt"),
    ({"sim.control_dt": 5e-5}, "sim.control_dt = 5e-05 must be an integer multiple of sim.dt"),
    ({"sim.control_dt": 0.0}, "sim.control_dt"),
    ({"sim.control_dt": 0.5, "sim.t_final": 1.0}, r"sim.control_dt = 0.5 is 2 step\(s\)"),
    ({"actuator.torque_limit": 0.0}, "actuator.torque_limit"),
    ({"actuator.torque_limit": -5.0}, "actuator.torque_limit"),
    ({"actuator.torque_limit": [30.0, -1.0]}, r"actuator.torque_limit\[1\]"),
    ({"actuator.bogus": 1}, "actuator.bogus: unknown key"),
])
def test_bad_real_loop_settings_name_the_key(over, match):
    with pytest.raises(ConfigError, match=match):
        load_config("paper", over)


def test_a_torque_limit_per_joint_must_match_the_joints():
    with pytest.raises(Exception, match=r"actuator.torque_limit .* one value or 2"):
        run(load_config("paper", {"actuator.torque_limit": [1.0, 2.0, 3.0], "sim.t_final": 0.01}))
