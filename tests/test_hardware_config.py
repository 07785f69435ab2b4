"""The built-in `hardware` config: the paper's arm in a real loop (1 kHz control, 40 N m box,
one period of delay, 16-bit encoders, filtered differenced velocity) with the semi-implicit law
meets the targets it was made for."""

import numpy as np

from fosmc.build import build_scenario, run
from fosmc.config import load_config
from fosmc.metrics import chattering_index


def test_hardware_is_what_it_says():
    sc = build_scenario(load_config("hardware"))
    spec = sc.spec
    assert spec.control_dt == 1e-3 and spec.plant_dt == 1e-4 and spec.limits(2).tolist() == [40.0, 40.0]
    assert spec.delay == 1 and spec.q_resolution == 2 * np.pi / 2**16 and spec.velocity == "none"
    assert sc.controller.implicit and sc.controller.torque_limit.tolist() == [40.0, 40.0]


def test_hardware_run_converges_inside_the_box():
    for over, chatter in (({}, None), ({"sensor.q_resolution": 0.0}, 100.0)):
        r = run(load_config("hardware", over))
        assert r.info.status == "ok"
        assert np.max(np.abs(r.e1[r.t >= 5.0])) <= 1e-3
        assert np.max(np.abs(r.tau)) <= 40.0
        if chatter is not None:  # without quantisation; with it the index is reported (docs/real-arm.md)
            assert np.all(chattering_index(r.t, r.tau, 1.0) <= chatter)
