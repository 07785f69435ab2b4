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


LIMITS = {"max_velocity": [1.0, 1.5], "max_acceleration": [4.0, 3.0], "max_jerk": [40.0, 25.0]}


@pytest.mark.parametrize("given", [("max_velocity",), ("max_velocity", "max_acceleration"),
                                   ("max_velocity", "max_acceleration", "max_jerk"), ("max_jerk",)])
def test_waypoints_timed_by_limits_stay_within_them_and_pass_through_every_point(given):
    """Without times, six waypoints are timed by the limits: on the compiled samples the rate,
    acceleration and jerk stay within them, one is met (the one time scale is as fast as they
    allow), and the profile passes through every waypoint."""
    limits = {k: LIMITS[k] for k in given}
    ref = waypoint_reference(None, POSITIONS, **limits)
    times = ref.marks[0]
    assert times[0] == 0.0 and np.all(np.diff(times) > 0)
    np.testing.assert_allclose(sample(ref, times)[0], POSITIONS, atol=1e-9, rtol=0)
    t = np.linspace(0.0, times[-1], 400_001)
    _, dq, ddq = sample(ref, t)
    jerk = np.diff(ddq, axis=0) / np.diff(t)[:, None]
    peaks = {"max_velocity": np.abs(dq).max(axis=0), "max_acceleration": np.abs(ddq).max(axis=0),
             "max_jerk": np.abs(jerk).max(axis=0)}
    ratios = [peaks[k] / np.array(v) for k, v in limits.items()]
    assert max(r.max() for r in ratios) <= 1.0 + 1e-6  # the jerk by differences of the samples
    assert max(r.max() for r in ratios) >= 0.999  # the binding limit is reached


def test_waypoints_are_timed_by_the_urdf_velocity_limits_by_default():
    from extras import EXAMPLES, require

    require("pinocchio")
    positions = [[0.1, -1.1, 1.4, -0.2, 0.6, 0.1], [0.6, -0.8, 1.0, 0.2, 0.2, 0.5], [0.1, -1.1, 1.4, -0.2, 0.6, 0.1]]
    cfg = load_config(EXAMPLES / "arm6" / "config.toml", {
        "plant.kind": "pinocchio", "plant.model": str(EXAMPLES / "arm6" / "arm6.urdf"), "reference.kind": "waypoints",
        "reference.positions": positions, "sim.t_final": 0.5})
    ref = build_scenario(cfg).reference
    dq = sample(ref, np.linspace(0.0, ref.marks[0][-1], 100_001))[1]
    np.testing.assert_allclose(np.abs(dq).max(), 20.0, rtol=1e-6)  # the URDF's 20 rad/s, met by the widest move


def test_waypoints_track_as_the_quintic_reference_does():
    """The paper arm through the waypoints tracks with the accuracy of the quintic reference over
    the same moves at the same peak rate (max |e| after 0.5 s, both from the first waypoint)."""
    base = {"initial.q0": POSITIONS[0], "sim.t_final": 4.0}
    r = run(load_config("paper", {**base, "reference.kind": "waypoints", "reference.positions": POSITIONS,
                                  "reference.max_velocity": 1.0}))
    peak = np.abs(r.dqd).max(axis=0)
    d = np.abs(np.subtract(POSITIONS[2], POSITIONS[0]))
    quintic = run(load_config("paper", {**base, "reference.kind": "quintic", "reference.start": POSITIONS[0],
                                        "reference.goal": POSITIONS[2], "reference.duration": float(15 / 8 * d.max() / peak.max())}))
    late = r.t >= 0.5
    e_wp, e_q = np.abs(r.e1[late]).max(), np.abs(quintic.e1[late]).max()
    assert e_wp <= 2.0 * e_q, (e_wp, e_q)
    assert r.info.reference_marks["q"] == POSITIONS


def test_waypoint_and_limit_mistakes_are_named():
    with pytest.raises(ConfigError, match="reference.times is missing"):
        build_scenario(load_config("paper", {"reference.kind": "waypoints", "reference.positions": POSITIONS}))
    with pytest.raises(ConfigError, match="rows 1 and 2 are the same waypoint"):
        waypoint_reference(None, [[0, 0], [1, 1], [1, 1]], max_velocity=1.0)
    with pytest.raises(ConfigError, match=r"reference.max_velocity = \[1.0, 2.0, 3.0\]: one value or 2 values"):
        waypoint_reference(None, POSITIONS, max_velocity=[1.0, 2.0, 3.0])
    with pytest.raises(ConfigError, match="reference.max_jerk = -1.0"):
        waypoint_reference(None, POSITIONS, max_jerk=-1.0)
    with pytest.raises(ConfigError, match="reference.positions is required"):
        build_scenario(load_config("paper", {"reference.kind": "waypoints", "reference.times": [0.0, 1.0]}))


def test_a_reference_outside_the_models_limits_is_a_warning_naming_the_waypoint():
    from extras import EXAMPLES, require

    from fosmc.errors import ConfigWarning

    require("pinocchio")
    over = {"plant.kind": "pinocchio", "plant.model": str(EXAMPLES / "arm6" / "arm6.urdf"), "sim.t_final": 2.0,
            "reference.kind": "waypoints", "reference.times": [0.0, 0.5, 1.0],
            "reference.positions": [[0.1, -1.1, 1.4, -0.2, 0.6, 0.1], [7.0, -1.1, 1.4, -0.2, 0.6, 0.1],
                                    [0.1, -1.1, 1.4, -0.2, 0.6, 0.1]]}
    with pytest.warns(ConfigWarning) as caught:
        sc = build_scenario(load_config(EXAMPLES / "arm6" / "config.toml", over))
    texts = [str(w.message) for w in caught]
    assert any("joint 'joint1' leaves its position limits [-6.283, 6.283]" in m and "row 1 of reference.positions" in m
               for m in texts), texts
    assert any("joint 'joint1' leaves its velocity limit 20" in m for m in texts), texts
    assert sc.notes == tuple(m for m in texts if m.startswith("reference:"))
