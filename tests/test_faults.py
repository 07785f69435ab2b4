"""Faults as timed events ([[fault]]: effectiveness, bias, lock) and the actuator's lag
(actuator.lag): the delivered torque exactly factor x command + bias from the fault's sample, a
locked joint held, the lag's step response in closed form, every run replayed by an independent
numpy integration of the plant, both engines bit-equal, bad tables refused by index and key."""

from pathlib import Path

import numpy as np
import pytest

from extras import require
from fosmc.build import build_scenario
from fosmc.config import config_from_dict, load_config
from fosmc.errors import ConfigError, FosmcError
from fosmc.faults import impact
from fosmc.metrics import summary
from fosmc.result import thin_index
from fosmc.simulate import simulate

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
CONSTANT = {"reference.kind": "constant", "reference.value": [0.5, 2.0], "disturbance.kind": "none"}


def _config(base="paper", faults=(), **overrides):
    d = load_config(base, overrides).to_dict()
    d["fault"] = [dict(f) for f in faults]
    return config_from_dict(d)


def _replay(sc, r):
    """The plant driven by the logged torque r.tau through the lag and the faults, integrated
    here: numpy RK4 on the plant model's own M(q) and C(q, dq) dq + G(q), the lag's exact
    solution at the stage times, the locked joints' reduced system and their impact. Returns q,
    dq and the delivered torque at every sample."""
    spec, model = sc.spec, sc.plant.model
    n, N, m, hp = r.q.shape[1], r.q.shape[0] - 1, spec.control_every, spec.plant_dt
    T = spec.actuator.lags(n)
    dh = np.where(T > 0, np.exp(-0.5 * hp / np.where(T > 0, T, 1)), 0.0)
    df = np.where(T > 0, np.exp(-hp / np.where(T > 0, T, 1)), 0.0)
    td_all = sc.disturbance.evaluate(np.arange(2 * N * m + 1) * (hp / 2))
    q, dq = np.empty_like(r.q), np.empty_like(r.dq)
    q[0], dq[0] = spec.q0, spec.dq0
    delivered = np.empty_like(r.tau)
    y = np.zeros(n)

    def accel(qq, vv, force, locked):
        M, b = model.mass_matrix(qq), model.bias(qq, vv)
        free = locked == 0
        a = np.zeros(n)
        a[free] = np.linalg.solve(M[np.ix_(free, free)], (force - b)[free])
        return a

    for k in range(N + 1):
        gain, bias, locked, starts = np.ones(n), np.zeros(n), np.zeros(n), False
        for f in sorted(spec.faults, key=lambda f: f.first_sample(spec.control_dt)):
            first = f.first_sample(spec.control_dt)
            if first <= k:
                if f.kind == "effectiveness":
                    gain[f.joint] = f.factor
                elif f.kind == "bias":
                    bias[f.joint] = f.value
                else:
                    locked[f.joint], starts = 1.0, starts or first == k
        if starts:
            dq[k] = impact(model.mass_matrix(q[k]), dq[k], locked)
        u = r.tau[k]
        y = np.where(df == 0, u, y)
        delivered[k] = gain * y + bias
        if k == N:
            break
        qq, vv = q[k].copy(), dq[k].copy()
        for j in range(m):
            td = td_all[2 * (k * m + j) : 2 * (k * m + j) + 3]
            stage = [u + (y - u) * c for c in (1.0, dh, df)]
            f0, f1, f2 = (td[i] + gain * stage[i] + bias for i in range(3))
            y = stage[2]
            a1 = accel(qq, vv, f0, locked)
            a2 = accel(qq + 0.5 * hp * vv, vv + 0.5 * hp * a1, f1, locked)
            v2 = vv + 0.5 * hp * a1
            v3 = vv + 0.5 * hp * a2
            a3 = accel(qq + 0.5 * hp * v2, v3, f1, locked)
            v4 = vv + hp * a3
            a4 = accel(qq + hp * v3, v4, f2, locked)
            qq, vv = qq + hp / 6 * (vv + 2 * v2 + 2 * v3 + v4), vv + hp / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        q[k + 1], dq[k + 1] = qq, vv
    return q, dq, delivered


FAULTS = [{"kind": "effectiveness", "joint": 1, "time": 0.3, "factor": 0.5},
          {"kind": "bias", "joint": "joint2", "time": 0.45, "value": 3.0},
          {"kind": "effectiveness", "joint": 1, "time": 0.7, "factor": 0.8}]


def test_delivered_torque_is_factor_times_command_plus_bias_from_the_fault_sample():
    cfg = _config(faults=FAULTS, **{"sim.t_final": 1.0})
    sc = build_scenario(cfg)
    r = simulate(sc)
    t = r.t
    gain = np.where(t >= 0.7 - 1e-12, 0.8, np.where(t >= 0.3 - 1e-12, 0.5, 1.0))
    np.testing.assert_array_equal(r.tau_delivered[:, 0], gain * r.tau[:, 0])
    np.testing.assert_array_equal(r.tau_delivered[:, 1], r.tau[:, 1] + np.where(t >= 0.45 - 1e-12, 3.0, 0.0))
    q, dq, delivered = _replay(sc, r)
    np.testing.assert_array_equal(delivered, r.tau_delivered)
    np.testing.assert_allclose(r.q, q, rtol=0, atol=1e-10)
    np.testing.assert_allclose(r.dq, dq, rtol=0, atol=1e-8)
    # the faults are listed in summary.json (and result.json), joints 1-based, with their names
    listed = summary(r)["faults"]
    assert listed[0] == {"kind": "effectiveness", "joint": 1, "joint_name": "joint1", "time": 0.3, "factor": 0.5}
    assert listed[1]["value"] == 3.0 and listed[1]["joint"] == 2


def test_a_fault_between_samples_starts_at_the_next_one():
    cfg = _config(faults=[{"kind": "bias", "joint": 1, "time": 0.0125, "value": 2.0}],
                  **{"sim.t_final": 0.1, "sim.dt": 1e-3, "sim.control_dt": 5e-3, "controller.kind": "ctc"})
    r = simulate(build_scenario(cfg))
    on = r.tau_delivered[:, 0] - r.tau[:, 0]
    np.testing.assert_array_equal(on, np.where(np.arange(r.t.size) >= 3, 2.0, 0.0))  # 0.0125 s -> t_3 = 0.015 s


def test_the_lag_step_response_is_the_closed_form():
    """The delivered torque follows the lag's exact recursion in any run, and under a command
    held at U from rest it is U (1 - exp(-t/T))."""
    T = 0.004
    cfg = _config(**{"sim.t_final": 0.05, "sim.dt": 1e-4, "sim.control_dt": 1e-3, "actuator.lag": T,
                     "controller.kind": "ctc", **CONSTANT,
                     "initial.q0": [0.5, 2.0], "initial.dq0": [0.0, 0.0]})
    sc = build_scenario(cfg)
    r = simulate(sc)
    # the computed-torque command at rest on a constant reference is the gravity torque, which
    # changes as the arm sags; the delivered torque is the lag's exact response to it
    q, dq, delivered = _replay(sc, r)
    np.testing.assert_allclose(r.tau_delivered, delivered, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.q, q, rtol=0, atol=1e-12)
    # over the first period the command is tau_0 held: y(t_1) = tau_0 (1 - exp(-h/T)) exactly
    np.testing.assert_allclose(r.tau_delivered[1], r.tau[0] * (1 - np.exp(-1e-3 / T)), rtol=1e-13)
    # and from rest under one command held for good (a locked arm: gravity's torque constant)
    held = _config(faults=[{"kind": "lock", "joint": 1, "time": 0.0}, {"kind": "lock", "joint": 2, "time": 0.0}],
                   **{"sim.t_final": 0.05, "sim.dt": 1e-4, "sim.control_dt": 1e-3, "actuator.lag": T,
                      "controller.kind": "ctc", **CONSTANT})
    r = simulate(build_scenario(held))
    U = r.tau[0]
    np.testing.assert_array_equal(r.tau, np.broadcast_to(U, r.tau.shape))
    np.testing.assert_allclose(r.tau_delivered, U * (1 - np.exp(-r.t / T))[:, None], rtol=1e-12, atol=1e-12)


def test_a_locked_joint_stops_and_the_other_keeps_tracking():
    # computed torque on a sinusoid whose second joint stands still: locked at 1 s where it is,
    # its error stays what it was and joint 1 tracks as well as without the fault (the PD law's
    # error comes from the nominal model's masses)
    ref = {"reference.kind": "sinusoid", "reference.offset": [0.0, 1.0], "reference.amplitude": [0.5, 0.0],
           "reference.frequency": [0.5, 0.0], "reference.phase": [0.0, 0.0]}
    run = {"sim.t_final": 3.0, "sim.dt": 1e-3, "controller.kind": "ctc", "controller.ctc_kp": 100.0,
           "controller.ctc_kd": 20.0, "initial.q0": [0.0, 1.05], "disturbance.kind": "none", **ref}
    healthy = simulate(build_scenario(_config(**run)))
    sc = build_scenario(_config(faults=[{"kind": "lock", "joint": "joint2", "time": 1.0}], **run))
    r = simulate(sc)
    k = int(np.searchsorted(r.t, 1.0 - 1e-12))
    assert r.dq[k - 1, 1] != 0.0
    assert np.max(np.abs(r.dq[k:, 1])) <= 1e-12
    np.testing.assert_array_equal(r.q[k:, 1], r.q[k, 1])
    after = r.t >= 1.0
    assert np.max(np.abs(r.e1[after, 0])) <= np.max(np.abs(healthy.e1[after, 0]))
    np.testing.assert_array_equal(r.e1[after, 1], r.e1[k, 1])
    q, dq, _ = _replay(sc, r)
    np.testing.assert_allclose(r.q, q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(r.dq, dq, rtol=0, atol=1e-7)


def test_the_lock_is_a_plastic_impact():
    M = np.array([[3.0, 1.0, 0.5], [1.0, 2.0, 0.2], [0.5, 0.2, 1.0]])
    dq = np.array([0.4, -1.0, 2.0])
    locked = np.array([0.0, 1.0, 0.0])
    after = impact(M, dq, locked)
    assert after[1] == 0.0
    free = [0, 2]
    np.testing.assert_allclose((M @ after)[free], (M @ dq)[free], rtol=1e-14)  # momentum of the free joints kept
    assert after @ M @ after < dq @ M @ dq  # kinetic energy lost


@pytest.mark.parametrize("extra", [{}, {"actuator.lag": [0.003, 0.001], "sim.control_dt": 2e-4},
                                   {"actuator.torque_limit": 40.0, "actuator.lag": 0.002}])
def test_every_engine_gives_the_same_bits(extra):
    faults = [*FAULTS, {"kind": "lock", "joint": 2, "time": 0.8}]
    cfg = _config(faults=faults, **{"sim.t_final": 1.2, "sim.dt": 1e-4, **extra})
    sc = build_scenario(cfg)
    a, b = simulate(sc), simulate(sc, engine="python")
    for name in ("q", "dq", "tau", "tau_cmd", "tau_delivered", "s"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    # the thinned (chunked) compiled run continues the actuator's state across chunks
    thin = simulate(build_scenario(cfg.with_overrides({"sim.log_every": 7})))
    keep = thin_index(a.t.size, 7)
    for name in ("q", "dq", "tau_delivered"):
        np.testing.assert_array_equal(getattr(thin, name), getattr(a, name)[keep], err_msg=name)
    np.testing.assert_array_equal(thin.full.tau, a.tau)


def test_without_faults_or_lag_nothing_changes():
    cfg = load_config("paper", {"sim.t_final": 0.5})
    r = simulate(build_scenario(cfg))
    assert r.tau_delivered is None and "faults" not in summary(r)
    zero = simulate(build_scenario(cfg.with_overrides({"actuator.lag": 0.0})))
    np.testing.assert_array_equal(zero.q, r.q)


def test_urdf_plant_faults_compiled_and_pinocchio_agree():
    require("pinocchio")
    base = str(EXAMPLES / "arm3" / "config.toml")
    faults = [{"kind": "effectiveness", "joint": 1, "time": 0.2, "factor": 0.6},
              {"kind": "lock", "joint": 3, "time": 0.4}]
    runs = {}
    for dynamics in ("compiled", "engine"):
        cfg = _config(base, faults, **{"sim.t_final": 0.8, "plant.kind": "pinocchio", "actuator.lag": 0.002,
                                       "plant.model": str(EXAMPLES / "arm3" / "arm3.urdf"), "plant.dynamics": dynamics})
        sc = build_scenario(cfg)
        runs[dynamics] = r = simulate(sc)
        k = int(np.searchsorted(r.t, 0.4 - 1e-12))
        assert np.max(np.abs(r.dq[k:, 2])) <= 1e-12
        if dynamics == "engine":  # Pinocchio's ABA through numpy RK4, replayed on Pinocchio's M and b
            q, dq, _ = _replay(sc, r)
            np.testing.assert_allclose(r.q, q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(runs["compiled"].q, runs["engine"].q, rtol=0, atol=1e-9)


@pytest.mark.parametrize(("fault", "match"), [
    ({"kind": "jam", "joint": 1, "time": 1.0}, r"fault\[0\]\.kind = 'jam'"),
    ({"kind": "lock", "joint": "elbw", "time": 1.0}, r"fault\[0\]\.joint = 'elbw' is not a joint of the model"),
    ({"kind": "lock", "joint": 3, "time": 1.0}, r"fault\[0\]\.joint = 3"),
    ({"kind": "lock", "joint": 1, "time": -1.0}, r"fault\[0\]\.time = -1.0"),
    ({"kind": "effectiveness", "joint": 1, "time": 1.0, "factor": 1.5}, r"fault\[0\]\.factor = 1.5"),
    ({"kind": "effectiveness", "joint": 1, "time": 1.0}, r"fault\[0\].*needs factor"),
    ({"kind": "lock", "joint": 1, "time": 1.0, "value": 2.0}, r"fault\[0\].*value does not apply"),
    ({"kind": "bias", "joint": 1, "time": 1.0, "value": 1.0, "torque": 2}, r"fault\[0\]\.torque: unknown key"),
])
def test_bad_fault_tables_are_refused_by_index_and_key(fault, match):
    with pytest.raises(FosmcError, match=match):
        build_scenario(_config(faults=[{"kind": "bias", "joint": 1, "time": 0.0, "value": 0.0}, fault][1:]))


def test_a_bad_fault_table_is_one_line_and_exit_2(tmp_path):
    from click.testing import CliRunner

    from fosmc.cli import main

    cfg = tmp_path / "c.toml"
    cfg.write_text(load_config("paper", {"sim.t_final": 0.1}).to_toml() + '[[fault]]\nkind = "lock"\njoint = 1\n'
                   'time = 0.0\n[[fault]]\nkind = "effectiveness"\njoint = 2\ntime = 0.5\nfactor = 2.0\n')
    res = CliRunner().invoke(main, ["run", str(cfg), "--out", str(tmp_path / "o"), "--no-plots"])
    assert res.exit_code == 2
    lines = [line for line in res.output.splitlines() if line.strip()]
    assert len(lines) == 1 and "fault[1].factor = 2.0" in lines[0], res.output


def test_mujoco_refuses_a_lock_by_name():
    require("mujoco")
    base = str(EXAMPLES / "arm3" / "config.toml")
    cfg = _config(base, [{"kind": "lock", "joint": 1, "time": 0.1}],
                  **{"plant.kind": "mujoco", "plant.model": str(EXAMPLES / "arm3" / "arm3.xml"), "sim.t_final": 0.2})
    with pytest.raises(ConfigError, match=r"fault\[0\]\.kind = 'lock'.*MujocoPlant"):
        build_scenario(cfg)


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_a_lock_at_t0_stops_a_moving_joint_before_the_first_sample(engine):
    cfg = _config(faults=[{"kind": "lock", "joint": 2, "time": 0.0}],
                  **{"sim.t_final": 0.2, "sim.dt": 1e-3, "controller.kind": "ctc", "initial.dq0": [0.5, -1.0]})
    sc = build_scenario(cfg)
    r = simulate(sc, engine=engine)
    assert r.dq[0, 1] == 0.0 and np.max(np.abs(r.dq[:, 1])) == 0.0
    M = sc.plant.model.mass_matrix(np.array(cfg.initial.q0))
    np.testing.assert_allclose(r.dq[0], impact(M, np.array([0.5, -1.0]), np.array([0.0, 1.0])), rtol=1e-13)
    q, dq, _ = _replay(sc, r)
    np.testing.assert_allclose(r.q, q, rtol=0, atol=1e-10)
