"""Measurement noise: the controller reads q + n_q, dq + n_dq; the plant and the logs stay true."""

import numpy as np
import pytest

from fosmc.config import load_config
from fosmc.errors import ConfigError
from fosmc.build import run


def test_noisy_run_is_seeded_and_logs_the_true_state():
    base = {"sim.t_final": 0.3, "sim.noise_q": 1e-4, "sim.noise_dq": 1e-3}
    a, b = run(load_config("paper", base)), run(load_config("paper", base))
    c = run(load_config("paper", {**base, "seed": 1}))
    clean = run(load_config("paper", {"sim.t_final": 0.3}))
    assert a.info.engine == "compiled" and a.info.noise_q == 1e-4
    np.testing.assert_array_equal(a.tau, b.tau)
    assert not np.array_equal(a.tau, c.tau) and not np.array_equal(a.tau, clean.tau)
    np.testing.assert_array_equal(a.e1, a.q - a.qd)  # logged error is the true one
    assert np.abs(a.e1 - clean.e1).max() < 1e-2  # small noise, small effect


def test_noise_reaches_the_controller_exactly():
    """Replaying the controller on (true state + the same noise draws) reproduces the torques."""
    from fosmc.build import build_scenario
    from fosmc.references import sample

    cfg = load_config("paper", {"sim.t_final": 0.05, "sim.noise_q": 1e-3, "sim.noise_dq": 2e-3, "seed": 7})
    r = run(cfg)
    sc = build_scenario(cfg)
    rng = np.random.default_rng(7)
    K = r.t.size
    nq, ndq = 1e-3 * rng.standard_normal((K, 2)), 2e-3 * rng.standard_normal((K, 2))
    qd, dqd, ddqd = sample(sc.reference, r.t)
    st = sc.controller.init_state()
    taus = [sc.controller.step(st, r.q[k] + nq[k], r.dq[k] + ndq[k], qd[k], dqd[k], ddqd[k]).tau for k in range(K)]
    np.testing.assert_allclose(taus, r.tau, rtol=1e-13, atol=1e-9)


def test_negative_noise_is_rejected():
    with pytest.raises(ConfigError, match="sim.noise_q"):
        load_config("paper", {"sim.noise_q": -1.0})


@pytest.mark.parametrize("overrides", [{"sim.noise_q": 1e-4, "sim.noise_dq": 1e-3, "seed": 5},
                                       {"disturbance.hold": "step"}], ids=["noise", "step-hold"])
def test_loop_features_give_the_same_numbers_in_both_engines(overrides):
    """Measurement noise and the held disturbance are steps of the shared loop: every engine has them."""
    from fosmc.result import SIGNALS

    cfg = load_config("paper", {"sim.t_final": 0.2, **overrides})
    a, b = run(cfg, engine="compiled"), run(cfg, engine="python")
    assert (a.info.engine, b.info.engine) == ("compiled", "python")
    for name in SIGNALS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
