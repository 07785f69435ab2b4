"""The estimator inside the controller: every kind against an independent numpy implementation
over whole runs, engines and RealTimeController equal, the older sensor spelling unchanged,
and bad keys named."""

import numpy as np
import pytest

import estimators_numpy as ref
from fosmc.build import build_scenario, run
from fosmc.config import load_config
from fosmc.errors import ConfigError, OptionError
from fosmc.estimator import EstimatorSpec
from fosmc.metrics import summary
from fosmc.realtime import RealTimeController
from fosmc.result import Result

KINDS = {
    "difference": {"estimator.kind": "difference", "estimator.cutoff": 50.0},
    "difference-raw": {"estimator.kind": "difference"},
    "kalman": {"estimator.kind": "kalman", "estimator.accel_noise": 0.3},
    "eso": {"estimator.kind": "eso", "estimator.accel_noise": 0.02, "estimator.disturbance_noise": 1.0},
    "levant": {"estimator.kind": "levant", "estimator.lipschitz": 50.0},
}


def _config(kind, t_final=0.5, **over):
    """``hardware`` (1 kHz, one period of delay, 2^16-count encoder, q only) with this estimator."""
    return load_config("hardware", {"estimator": {}, "sim.t_final": t_final, **KINDS[kind], **over})


def _numpy_estimate(cfg, r):
    sc = build_scenario(cfg)
    spec, est = sc.spec, sc.spec.estimator
    h, d = spec.control_dt, spec.sensor.delay
    z = ref.sensor_output(r.q, d, spec.sensor.q_resolution)
    a = ref.model_acceleration(sc.controller.nominal, r.q_hat, r.dq_hat, r.tau)
    variance = np.asarray(spec.sensor.q_resolution) ** 2 / 12
    if est.kind == "difference":
        return ref.difference(z, a, h, d, est.alpha(h), est.predict_delay)
    if est.kind in ("kalman", "eso"):
        return ref.kalman(z, a, h, d, variance, est.accel_noise, est.disturbance_noise, est.predict_delay)
    return ref.levant(z, a, h, d, est.lipschitz, est.predict_delay)


ENCODERS = {"one": {}, "per-joint": {"sensor.q_resolution": [2 * np.pi / 2**16, 2 * np.pi / 2**12]}}


@pytest.mark.parametrize("encoder", list(ENCODERS))
@pytest.mark.parametrize("predict", [False, True])
@pytest.mark.parametrize("kind", list(KINDS))
def test_estimate_equals_numpy_over_a_run(kind, predict, encoder):
    cfg = _config(kind, **{"estimator.predict_delay": predict, **ENCODERS[encoder]})
    r = run(cfg)
    q_hat, dq_hat = _numpy_estimate(cfg, r)
    np.testing.assert_allclose(r.q_hat, q_hat, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(r.dq_hat, dq_hat, rtol=1e-9, atol=1e-9)
    # the estimate is not the sensor's output: the filter changed what the law reads
    assert not np.array_equal(r.dq_hat, np.zeros_like(r.dq_hat))


@pytest.mark.parametrize("delay", [0, 2])
def test_eso_without_quantisation_or_delay_also_matches(delay):
    cfg = _config("eso", **{"sensor.delay": delay, "sensor.q_resolution": 0.0, "sensor.noise_q": 1e-5,
                            "estimator.predict_delay": delay > 0})
    r = run(cfg)
    sc = build_scenario(cfg)
    spec = sc.spec
    # with noise the sensor output is not reproducible from q alone: read it from the estimator's
    # own first step (kg = 0 starts from the measurement) is not enough, so compare the kalman
    # recursion on the noisy measurements drawn with the run's seed
    rng = np.random.default_rng(spec.sensor.noise_seed)
    noise = spec.sensor.noise_q * rng.standard_normal(r.q.shape)
    z = ref.sensor_output(r.q + noise, delay, 0.0)
    a = ref.model_acceleration(sc.controller.nominal, r.q_hat, r.dq_hat, r.tau)
    q_hat, dq_hat = ref.kalman(z, a, spec.control_dt, delay, spec.sensor.noise_q ** 2, 0.02, 1.0, delay > 0)
    np.testing.assert_allclose(r.q_hat, q_hat, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(r.dq_hat, dq_hat, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("encoder", list(ENCODERS))
@pytest.mark.parametrize("kind", ["difference", "eso", "levant"])
def test_engines_give_the_same_bits(kind, encoder):
    cfg = _config(kind, 0.3, **{"estimator.predict_delay": kind == "eso", **ENCODERS[encoder]})
    a, b = run(cfg, engine="compiled"), run(cfg, engine="python")
    for name in ("q", "dq", "tau", "tau_cmd", "s", "q_hat", "dq_hat"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_thinned_logs_keep_the_estimate_rows():
    cfg = _config("eso", 0.3)
    full = run(cfg)
    thin = run(load_config("hardware", {"estimator": {}, "sim.t_final": 0.3, **KINDS["eso"], "sim.log_every": 7}))
    idx = np.unique(np.r_[np.arange(0, full.t.size, 7), full.t.size - 1])
    np.testing.assert_array_equal(thin.q_hat, full.q_hat[idx])
    np.testing.assert_array_equal(thin.dq_hat, full.dq_hat[idx])


def test_older_sensor_spelling_gives_the_same_run():
    old = load_config("hardware", {"estimator": {}, "sim.t_final": 0.3, "sensor.velocity": "difference",
                                   "sensor.velocity_cutoff": 50.0})
    new = _config("difference", 0.3)
    a, b = run(old), run(new)
    np.testing.assert_array_equal(a.tau, b.tau)
    np.testing.assert_array_equal(a.q_hat, b.q_hat)
    true = load_config("paper", {"sim.t_final": 0.05, "sensor.velocity": "true"})
    np.testing.assert_array_equal(run(true).tau, run(load_config("paper", {"sim.t_final": 0.05})).tau)


def test_result_keeps_the_estimate_and_the_summary_its_error(tmp_path):
    r = run(_config("eso", 0.3))
    r.save(tmp_path)
    back = Result.load(tmp_path)
    np.testing.assert_array_equal(back.q_hat, r.q_hat)
    np.testing.assert_array_equal(back.dq_hat, r.dq_hat)
    s = summary(r)
    np.testing.assert_allclose(s["estimation_error"], np.sqrt(np.mean((r.dq_hat - r.dq) ** 2, axis=0)), rtol=1e-14)
    np.testing.assert_allclose(s["q_estimation_error"], np.sqrt(np.mean((r.q_hat - r.q) ** 2, axis=0)), rtol=1e-14)
    plain = run(load_config("paper", {"sim.t_final": 0.05}))
    assert plain.q_hat is None and "estimation_error" not in summary(plain)
    plain.save(tmp_path / "plain")
    with np.load(tmp_path / "plain" / "result.npz") as data:
        assert "q_hat" not in data.files


def _drive(rt, cfg, steps):
    """RealTimeController against the compiled plant from Python, fed what the sensor gives:
    q one control period old (sensor.delay = 1), rounded to the encoder step."""
    sc = build_scenario(cfg)
    spec = sc.spec
    h, hp, m, res = spec.control_dt, spec.plant_dt, spec.control_every, spec.sensor.resolution(2)
    q, dq = np.array(spec.q0), np.array(spec.dq0)
    td = sc.disturbance.evaluate(np.arange(2 * steps * m + 1) * (hp / 2))
    history = [q.copy()]
    taus = []
    for k in range(steps):
        measured = history[max(k - spec.sensor.delay, 0)]
        tau = rt.step(k * h, res * np.floor(measured / res + 0.5)).copy()
        taus.append(tau)
        for j in range(m):
            qn, dqn = np.empty(2), np.empty(2)
            i = k * m + j
            sc.plant.step(q, dq, tau, td[2 * i : 2 * i + 3], hp, qn, dqn)
            q, dq = qn, dqn
        history.append(q.copy())
    return np.array(taus)


@pytest.mark.parametrize("encoder", list(ENCODERS))
@pytest.mark.parametrize("kind", ["eso", "difference"])
def test_realtime_controller_from_config_gives_the_runs_torque(kind, encoder):
    cfg = _config(kind, 1.0, **{"estimator.predict_delay": kind == "eso", **ENCODERS[encoder]})
    rt = RealTimeController.from_config(cfg)
    taus = _drive(rt, cfg, 1000)
    np.testing.assert_allclose(taus, run(cfg).tau[:1000], rtol=1e-9, atol=1e-9)
    snap = rt.save()
    a = rt.step(1.0, np.array([0.1, 0.2])).copy()
    rt.restore(snap)
    np.testing.assert_array_equal(rt.step(1.0, np.array([0.1, 0.2])), a)


def test_realtime_controller_needs_dq_without_an_estimator():
    sc = build_scenario(load_config("paper"))
    rt = RealTimeController(sc.controller, sc.reference)
    with pytest.raises(OptionError, match="dq"):
        rt.step(0.0, np.array([0.5, 2.0]))


@pytest.mark.parametrize("over, match", [
    ({"estimator.kind": "kalmann"}, "estimator.kind"),
    ({"estimator.kind": "kalman"}, "estimator.accel_noise"),
    ({"estimator.kind": "difference", "estimator.accel_noise": 1.0}, "estimator.accel_noise"),
    ({"estimator.kind": "eso", "estimator.accel_noise": 1.0}, "estimator.disturbance_noise"),
    ({"estimator.kind": "levant", "estimator.lipschitz": -1.0}, "estimator.lipschitz"),
    ({"estimator.kind": "none", "estimator.predict_delay": True}, "estimator.predict_delay"),
    ({"estimator.kind": "none"}, "estimator.kind"),  # sensor.velocity = 'none' leaves no velocity
    ({"estimator.kind": "kalman", "estimator.accel_noise": 1.0, "sensor.velocity": "difference"}, "sensor.velocity"),
    ({"estimator.kind": "difference", "sensor.velocity_cutoff": 5.0}, "sensor.velocity_cutoff"),
])
def test_bad_estimator_settings_are_named(over, match):
    with pytest.raises((ConfigError, OptionError), match=match):
        build_scenario(load_config("hardware", {"estimator": {}, **over}))


def test_estimator_spec_refuses_keys_of_other_kinds():
    with pytest.raises(OptionError, match="read only by estimator.kind = 'levant'"):
        EstimatorSpec(kind="kalman", accel_noise=1.0, lipschitz=3.0)
    assert EstimatorSpec(kind="difference").alpha(1e-3) == 1.0
    assert EstimatorSpec(kind="difference", cutoff=50.0).alpha(1e-3) == pytest.approx(1 - np.exp(-2 * np.pi * 0.05))


@pytest.mark.parametrize("kw, key", [({"delay": -1}, "sensor.delay"), ({"delay": 1.5}, "sensor.delay"),
                                     ({"q_resolution": -1e-4}, "sensor.q_resolution"),
                                     ({"noise_q": float("nan")}, "sensor.noise_q"),
                                     ({"rate_limit": 0.0}, "actuator.rate_limit"),
                                     ({"torque_limit": -1.0}, "actuator.torque_limit")])
def test_realtime_controller_names_a_bad_setting_by_its_config_key(kw, key):
    sc = build_scenario(load_config("paper"))
    with pytest.raises(OptionError, match=key):
        RealTimeController(sc.controller, sc.reference, **kw)
