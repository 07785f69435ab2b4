"""The momentum observer ([detection]): its residual against the closed form of a constant
unexplained torque, the alarm rule, a lock's detection delay, the config's checks."""

import numpy as np
import pytest

from fosmc.build import build_scenario
from fosmc.config import config_from_dict, load_config
from fosmc.detection import first_alarms
from fosmc.errors import FosmcError
from fosmc.metrics import summary
from fosmc.result import Result
from fosmc.simulate import simulate

EXACT = {"sim.t_final": 2.0, "sim.dt": 1e-4, "sim.control_dt": 1e-3, "controller.kind": "ctc",
         "controller.nominal_masses": [0.5, 1.5], "disturbance.kind": "none"}


def _config(faults=(), **overrides):
    d = load_config("paper", overrides).to_dict()
    d["fault"] = [dict(f) for f in faults]
    return config_from_dict(d)


@pytest.mark.parametrize("gain", [20.0, 50.0, [50.0, 200.0]])
def test_the_residual_of_a_bias_is_the_observer_lag_closed_form(gain):
    """An exact model, no disturbance: the residual is the rectangle rule's error (small) until a
    bias b acts, then the discrete first-order response b (1 - (1 - K h)^(k - k_f))."""
    b, h = 5.0, 1e-3
    cfg = _config([{"kind": "bias", "joint": 1, "time": 1.0, "value": b}],
                  **EXACT, **{"detection.threshold": 1.2, "detection.gain": gain})
    r = simulate(build_scenario(cfg))
    K = np.broadcast_to(np.asarray(gain, float), (2,))
    steps = np.arange(r.t.size) - 1000
    expected = np.where(steps >= 0, b * (1 - (1 - K[0] * h) ** np.maximum(steps, 0)), 0.0)
    np.testing.assert_allclose(r.residual[:, 0], expected, rtol=0, atol=1e-2)
    # the other joint: only the rectangle rule's error, largest in the start-up transient (the
    # accelerations), far below the threshold
    assert np.abs(r.residual[:, 1]).max() < 0.3
    # the alarm: the first sample at which b (1 - (1 - K h)^m) > 1.2 (not within 0.01 of it for these gains)
    m = int(np.ceil(np.log(1 - 1.2 / b) / np.log(1 - K[0] * h)))
    assert r.info.detection["alarm_time"] == [pytest.approx(1.0 + m * h), None]
    assert summary(r)["detection"]["alarm_time"][1] is None


def test_a_lock_alarms_within_a_few_periods_and_a_healthy_run_never():
    run = {**EXACT, "sim.t_final": 3.0, "detection.threshold": 2.0, "detection.persistence": 0.002}
    healthy = simulate(build_scenario(_config(**run)))
    assert healthy.info.detection["alarm_time"] == [None, None]
    locked = simulate(build_scenario(_config([{"kind": "lock", "joint": 2, "time": 1.5}], **run)))
    alarm = locked.info.detection["alarm_time"][1]
    assert alarm is not None and 1.5 <= alarm <= 1.5 + 0.002 + 3e-3  # persistence plus at most three periods


def test_the_residual_is_saved_and_loaded(tmp_path):
    cfg = _config(**{**EXACT, "sim.t_final": 0.2, "detection.threshold": 1.0})
    r = simulate(build_scenario(cfg))
    back = Result.load(r.save(tmp_path / "run"))
    np.testing.assert_array_equal(back.residual, r.residual)
    assert back.info.detection["threshold"] == 1.0
    assert simulate(build_scenario(load_config("paper", {"sim.t_final": 0.1}))).residual is None


def test_the_alarm_rule():
    t = np.arange(10) * 0.1
    r = np.array([0, 2, 0, 2, 2, 2, 0, 0, 0, 0], float)[:, None] * np.ones((1, 2))
    assert first_alarms(t, r, np.array([1.0, 1.0]), 0.0) == [pytest.approx(0.1)] * 2
    assert first_alarms(t, r, np.array([1.0, 1.0]), 0.2) == [pytest.approx(0.5)] * 2  # three samples above: 0.2 s
    assert first_alarms(t, r, np.array([1.0, 3.0]), 0.3) == [None, None]
    assert first_alarms(t, np.full((10, 1), 5.0), np.array([1.0]), 0.0) == [0.0]


@pytest.mark.parametrize(("overrides", "match"), [
    ({"detection.threshold": 1.0, "sim.log_every": 5}, r"sim.log_every = 5.*\[detection\]"),
    ({"detection.threshold": 0.0}, r"detection.threshold"),
    ({"detection.threshold": [1.0, 2.0, 3.0]}, r"detection.threshold = \[1.0, 2.0, 3.0\]"),
    ({"detection.threshold": 1.0, "detection.gain": -1.0}, r"detection.gain"),
    ({"detection.threshold": 1.0, "detection.persistence": -0.1}, r"detection.persistence"),
])
def test_bad_detection_keys_are_refused(overrides, match):
    with pytest.raises(FosmcError, match=match):
        build_scenario(load_config("paper", {"sim.t_final": 0.1, **overrides}))
