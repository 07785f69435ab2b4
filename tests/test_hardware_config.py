"""The built-in `hardware` config: the paper's arm in a real loop (1 kHz control, 40 N m box,
one period of delay, 16-bit encoders, no velocity sensor, an extended-state observer) with the
semi-implicit law meets the targets it was made for."""

import numpy as np

from fosmc.build import build_scenario, run
from fosmc.config import load_config
from fosmc.metrics import chattering_index


def test_hardware_is_what_it_says():
    sc = build_scenario(load_config("hardware"))
    spec = sc.spec
    assert spec.control_dt == 1e-3 and spec.plant_dt == 1e-4 and spec.actuator.limits(2).tolist() == [40.0, 40.0]
    s = spec.sensor
    assert s.delay == 1 and s.q_resolution == 2 * np.pi / 2**16 and s.velocity == "none"
    assert sc.controller.implicit and sc.controller.torque_limit.tolist() == [40.0, 40.0]
    assert spec.estimator.kind == "eso" and spec.estimator.predict_delay


def _rms_after(r, t0=5.0):
    return np.sqrt(np.mean(r.tau[r.t >= t0] ** 2, axis=0))


def test_hardware_run_meets_its_targets():
    """Smooth torque at the accuracy of the noise-free loop: the targets docs/real-arm.md quotes."""
    r = run(load_config("hardware"))
    ideal = run(load_config("hardware", {"estimator": {}, "sensor.q_resolution": 0.0, "sensor.delay": 0,
                                         "sensor.velocity": "measured"}))
    for res in (r, ideal):
        assert res.info.status == "ok" and np.max(np.abs(res.tau)) <= 40.0
    assert np.all(chattering_index(r.t, r.tau, 1.0) <= 500.0)
    assert np.max(np.abs(r.e1[r.t >= 5.0])) <= 5e-4
    sum_rms = np.sqrt(np.mean(r.e1 ** 2, axis=0)).sum()
    assert abs(sum_rms / 0.0467 - 1) <= 0.03
    np.testing.assert_allclose(_rms_after(r), _rms_after(ideal), rtol=0.2)


def test_a_coarser_encoder_still_converges():
    r = run(load_config("hardware", {"sensor.q_resolution": 2 * np.pi / 2**14}))
    assert r.info.status == "ok" and np.max(np.abs(r.e1[r.t >= 5.0])) <= 2e-3


def test_hardware_monte_carlo_keeps_the_torque_smooth():
    """100 draws of +-30 % mass and inertia and a 0-0.5 kg payload: none diverges, every draw
    chatters at most 2,000 N m/s and tracks within 1e-3 rad after 5 s."""
    rng = np.random.default_rng(12345)
    worst_chatter, worst_late = 0.0, 0.0
    for i in range(100):
        r = run(load_config("hardware", {"uncertainty.mass": 0.3, "uncertainty.inertia": 0.3,
                                         "uncertainty.payload_com": [1.0, 0.0, 0.0], "uncertainty.seed": 1000 + i,
                                         "uncertainty.payload_mass": float(rng.uniform(0.0, 0.5))}))
        assert r.info.status == "ok"
        worst_chatter = max(worst_chatter, float(chattering_index(r.t, r.tau, 1.0).max()))
        worst_late = max(worst_late, float(np.abs(r.e1[r.t >= 5.0]).max()))
    assert worst_chatter <= 2000.0 and worst_late <= 1e-3
