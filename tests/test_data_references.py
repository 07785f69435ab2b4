"""References from data: waypoints (a quintic spline from rest to rest) and recorded trajectories
(a CSV or a run's result.npz), compiled like the built-in references: through every waypoint,
equal to the underlying smooth function to the spline's accuracy, the compiled evaluator equal
to numpy's, engines and RealTimeController bit-equal, bad files named."""

import numpy as np
import pytest

from fosmc.build import build_scenario, run
from fosmc.config import load_config
from fosmc.errors import ConfigError
from fosmc.realtime import RealTimeController
from fosmc.references import file_reference, sample, waypoint_reference

TIMES = [0.0, 0.4, 1.0, 1.5, 2.2, 3.0]
POSITIONS = [[0.5, 2.0], [0.8, 1.6], [1.2, 1.2], [1.0, 1.4], [0.6, 1.9], [0.7, 1.7]]


def test_waypoints_pass_through_every_point_from_rest_to_rest():
    ref = waypoint_reference(TIMES, POSITIONS)
    q, dq, ddq = ref.evaluate(np.array(TIMES))
    np.testing.assert_allclose(q, POSITIONS, atol=1e-9, rtol=0)
    t = np.linspace(-0.5, 3.5, 4001)
    a, b = ref.evaluate(t), sample(ref, t)  # numpy and the compiled evaluator
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    # at rest at both ends, held outside; rate and acceleration continuous inside (finite differences)
    np.testing.assert_allclose(ref.evaluate(np.array([1e-9, 3.0 - 1e-9]))[1], 0.0, atol=1e-6)
    inner = (t > 0.01) & (t < 2.99)
    h = t[1] - t[0]
    np.testing.assert_allclose(np.gradient(a[0], h, axis=0)[inner], a[1][inner], atol=2e-4)
    np.testing.assert_allclose(np.gradient(a[1], h, axis=0)[inner], a[2][inner], atol=5e-3)
    assert np.all(a[1][t > 3.0] == 0) and np.all(a[0][t > 3.0] == a[0][-1])


def _analytic(t):
    return (np.stack([0.6 + 0.3 * np.sin(2 * t), 1.5 - 0.2 * np.cos(3 * t)], axis=1),
            np.stack([0.6 * np.cos(2 * t), 0.6 * np.sin(3 * t)], axis=1),
            np.stack([-1.2 * np.sin(2 * t), 1.8 * np.cos(3 * t)], axis=1))


def _csv(path, derivatives: int):
    t = np.arange(0.0, 2.0 + 1e-12, 0.01)  # 100 Hz
    q, dq, ddq = _analytic(t)
    cols = [t[:, None], q] + ([dq] if derivatives >= 1 else []) + ([ddq] if derivatives >= 2 else [])
    names = ["t", "q1", "q2"] + (["dq1", "dq2"] if derivatives >= 1 else []) + (["ddq1", "ddq2"] if derivatives >= 2 else [])
    np.savetxt(path, np.hstack(cols), delimiter=", ", header=" , ".join(names), comments="", fmt="%.17g")
    return path


@pytest.mark.parametrize("derivatives, tol", [(0, (2e-7, 2e-5, 2e-2)), (1, (1e-8, 1e-5, 5e-3)), (2, (1e-11, 1e-8, 1e-5))])
def test_a_csv_at_100_hz_equals_the_function_it_samples(tmp_path, derivatives, tol):
    ref = file_reference(_csv(tmp_path / "traj.csv", derivatives))
    t = np.linspace(0.05, 1.95, 777)  # between the samples, away from the free ends of the spline
    for got, want, atol in zip(ref.evaluate(t), _analytic(t), tol):
        np.testing.assert_allclose(got, want, atol=atol, rtol=0)


def _file_config(tmp_path, **extra):
    _csv(tmp_path / "traj.csv", 2)
    cfg_path = tmp_path / "cfg.toml"
    cfg_path.write_text('[sim]\nt_final = 0.5\n[reference]\nkind = "file"\npath = "traj.csv"\n'
                        '[initial]\nq0 = [0.6, 1.3]\ndq0 = [0.0, 0.0]\n')
    return load_config(cfg_path, extra)


def test_file_reference_in_both_engines_and_the_real_time_controller(tmp_path):
    cfg = _file_config(tmp_path)
    assert cfg.reference.path == str((tmp_path / "traj.csv").resolve())  # relative to the config file
    a, b = run(cfg, engine="compiled"), run(cfg, engine="python")
    for name in ("q", "qd", "dqd", "tau"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    np.testing.assert_allclose(a.qd, _analytic(a.t)[0], atol=1e-11)
    sc = build_scenario(cfg)
    rt = RealTimeController(sc.controller, sc.reference)
    h = cfg.sim.dt
    q, dq = np.array(cfg.initial.q0), np.array(cfg.initial.dq0)
    td = sc.disturbance.evaluate(np.arange(2 * 200 + 1) * (h / 2))
    taus = []
    for k in range(200):
        taus.append(rt.step(k * h, q, dq).copy())
        qn, dqn = np.empty(2), np.empty(2)
        sc.plant.step(q, dq, taus[-1], td[2 * k : 2 * k + 3], h, qn, dqn)
        q, dq = qn, dqn
    np.testing.assert_allclose(taus, a.tau[:200], rtol=1e-12, atol=1e-12)


def test_a_run_is_a_reference_too(tmp_path):
    from fosmc.outputs import write_run

    cfg = load_config("paper", {"sim.t_final": 0.3})
    write_run(run(cfg), cfg, tmp_path / "rec", with_plots=False)
    ref = file_reference(tmp_path / "rec" / "result.npz")
    r = np.load(tmp_path / "rec" / "result.npz")
    np.testing.assert_allclose(ref.evaluate(r["t"][1:-1])[0], r["q"][1:-1], atol=1e-12, rtol=0)


@pytest.mark.parametrize("body, words", [
    ("t,q1,q2\n0,0,0\n0,1,1\n", "times must increase"),
    ("t,q1,q2\n0,0,0\n1,nan,1\n", "not finite"),
    ("x,q1\n0,0\n1,1\n", "header must start with t"),
    ("t,q1,q2\n0,0\n1,1,1\n", "every row needs 3 numbers"),
    ("t,q1,q3\n0,0,0\n1,1,1\n", "columns q1 .. q2 expected"),
    ("t,q1,q2,ddq1,ddq2\n0,0,0,0,0\n1,1,1,0,0\n", "ddq columns need dq columns"),
])
def test_bad_trajectory_files_are_named(tmp_path, body, words):
    (tmp_path / "bad.csv").write_text(body)
    with pytest.raises(ConfigError, match=words):
        file_reference(tmp_path / "bad.csv")


def test_bad_waypoints_and_joint_counts_are_named(tmp_path):
    with pytest.raises(ConfigError, match="reference.times: times must increase"):
        waypoint_reference([0.0, 1.0, 1.0], [[0, 0], [1, 1], [2, 2]])
    with pytest.raises(ConfigError, match="one row of joint positions per time"):
        waypoint_reference([0.0, 1.0], [[0, 0]])
    with pytest.raises(ConfigError, match="has 3 joints but the plant has 2"):
        build_scenario(load_config("paper", {"reference.kind": "waypoints", "reference.times": [0.0, 1.0],
                                             "reference.positions": [[0, 0, 0], [1, 1, 1]]}))
    with pytest.raises(ConfigError, match="no such file"):
        build_scenario(load_config("paper", {"reference.kind": "file", "reference.path": str(tmp_path / "nope.csv")}))
