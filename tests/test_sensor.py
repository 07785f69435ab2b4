"""The measurement chain ([sensor]: delay, encoder quantisation, differenced and filtered
velocity, noise) and the actuator's rate limit, in every engine: a probe law defined here logs
what it measured (s = measured q, e2 = measured dq), which is checked against a numpy model of
the chain applied to the logged true state."""

import enum

import numpy as np
import pytest
from scipy.signal import lfilter

from fosmc._lazy import lazy_module
from fosmc.build import build_scenario, run
from fosmc.config import load_config
from fosmc.controllers import registry
from fosmc.controllers.law import Controller
from fosmc.engines.bundles import LoopParam
from fosmc.realtime import RealTimeController

K = lazy_module("fosmc.controllers.blocks")


class ProbeState(enum.IntEnum):
    W = 0


def probe_step(P, L, S, X):
    """Computed torque with PD on the measurement; logs the measurement as s and e2."""
    n = L[0]
    q, dq, qd, dqd, ddqd, M0, b0, tau, s, e2, xi = K.io(X, n)
    w = K.state(S, L, ProbeState.W)
    for i in range(n):
        s[i] = q[i]
        e2[i] = dq[i]
        w[i] = 40.0 * (dq[i] - dqd[i]) + 400.0 * (q[i] - qd[i]) - ddqd[i]
    K.apply_mass(M0, b0, w, tau)
    for k in range(3):
        xi[k] = 0.0


class Probe(Controller):
    kind = "sensor_probe"
    label = "sensor probe"
    kernel = staticmethod(probe_step)

    @classmethod
    def from_config(cls, keys):
        return {}

    def parameters(self):
        return {}

    def initial_state(self):
        return {ProbeState.W: np.zeros(self.n)}


@pytest.fixture(scope="module", autouse=True)
def probe_law():
    registry.register(Probe)
    yield
    registry.unregister(Probe.kind)


def chain(q, dq, nq, ndq, h, delay=0, res=0.0, difference=False, cutoff=None):
    """The sensor written from its description, on whole arrays (res: one step or one per joint)."""
    qm = q + nq
    for i, step in enumerate(np.broadcast_to(np.asarray(res, dtype=float), (q.shape[1],))):
        if step:
            qm[:, i] = step * np.floor(qm[:, i] / step + 0.5)
    if difference:
        raw = np.vstack([np.zeros((1, q.shape[1])), np.diff(qm, axis=0) / h])
        alpha = 1.0 if cutoff is None else 1.0 - np.exp(-2 * np.pi * cutoff * h)
        v = lfilter([alpha], [1.0, alpha - 1.0], raw, axis=0)
    else:
        v = dq + ndq
    idx = np.maximum(np.arange(q.shape[0]) - delay, 0)
    return qm[idx], v[idx]


def _noise(r, seed, sq, sdq):
    """The noise the run drew: one standard deviation or one per joint, q's draw first."""
    K, n = r.q.shape
    sq, sdq = np.asarray(sq, dtype=float), np.asarray(sdq, dtype=float)
    if not (np.any(sq > 0) or np.any(sdq > 0)):
        return np.zeros((K, n)), np.zeros((K, n))
    rng = np.random.default_rng(seed)
    return sq * rng.standard_normal((K, n)), sdq * rng.standard_normal((K, n))


SENSORS = {
    "delay": {"sensor.delay": 3},
    "encoder": {"sensor.q_resolution": 2 * np.pi / 65536},
    "difference": {"sensor.velocity": "difference"},
    "filtered": {"sensor.velocity": "difference", "sensor.velocity_cutoff": 80.0, "sensor.q_resolution": 1e-4,
                 "sensor.delay": 1},
    "noisy": {"sensor.noise_q": 1e-4, "sensor.noise_dq": 1e-3, "sensor.delay": 2, "seed": 4},
    # a rail in metres beside a revolute joint: each joint its own encoder and noise
    "per-joint": {"sensor.q_resolution": [1e-5, 2 * np.pi / 4096], "sensor.noise_q": [2e-6, 1e-4],
                  "sensor.noise_dq": [0.0, 1e-3], "sensor.delay": 1, "seed": 5},
}


@pytest.mark.parametrize("engine", ["compiled", "python"])
@pytest.mark.parametrize("name", sorted(SENSORS))
def test_the_law_sees_the_sensor_chain(name, engine):
    over = {"controller.kind": "sensor_probe", "sim.control_dt": 5e-4, "sim.t_final": 0.6, **SENSORS[name]}
    cfg = load_config("paper", over)
    r = run(cfg, engine=engine)
    s = cfg.sensor
    nq, ndq = _noise(r, cfg.seed, s.noise_q, s.noise_dq)
    qm, vm = chain(r.q, r.dq, nq, ndq, 5e-4, s.delay, s.q_resolution, s.velocity == "difference", s.velocity_cutoff)
    np.testing.assert_allclose(r.s, qm, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.e2, vm, rtol=1e-9, atol=1e-9)
    assert r.info.status == "ok" and np.max(np.abs(r.e1[-1])) < 0.05  # the PD still tracks


def test_sensor_state_continues_across_chunks_of_a_thinned_run():
    over = {"controller.kind": "sensor_probe", "sim.t_final": 3.5, "sim.log_every": 7, **SENSORS["filtered"]}
    full = run(load_config("paper", over | {"sim.log_every": 1}))
    thin = run(load_config("paper", over))  # 35,000 samples: two chunks of the compiled loop
    keep = np.searchsorted(full.t, thin.t)
    np.testing.assert_array_equal(thin.s, full.s[keep])
    np.testing.assert_array_equal(thin.e2, full.e2[keep])


def test_exact_sensor_defaults_leave_the_loop_as_it_was():
    sc = build_scenario(load_config("paper"))
    assert sc.spec.sensor.exact and sc.spec.loop_params()[LoopParam.REAL_SENSOR] == 0.0


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_rate_limit_bounds_the_slew_of_the_applied_torque(engine):
    over = {"controller.kind": "aftfosmc", "sim.control_dt": 1e-3, "sim.t_final": 1.0, "actuator.rate_limit": 500.0}
    r = run(load_config("paper", over), engine=engine)
    steps = np.abs(np.diff(np.vstack([np.zeros(2), r.tau]), axis=0))
    assert np.max(steps) <= 500.0 * 1e-3 * (1 + 1e-12)
    assert np.any(r.tau_cmd != r.tau)  # the limit acted
    clipped = np.clip(r.tau_cmd, np.vstack([np.zeros(2), r.tau[:-1]]) - 0.5, np.vstack([np.zeros(2), r.tau[:-1]]) + 0.5)
    np.testing.assert_array_equal(r.tau, clipped)


def test_realtime_controller_applies_the_rate_limit():
    sc = build_scenario(load_config("paper", {"controller.kind": "aftfosmc"}))
    rt = RealTimeController(sc.controller, sc.reference, torque_limit=30.0, rate_limit=1e4)
    prev = np.zeros(2)
    for k in range(50):
        tau = rt.step(k * sc.controller.control_dt, np.array([0.5, 2.0]), np.zeros(2)).copy()
        expected = np.clip(np.clip(rt.tau_cmd, prev - 1.0, prev + 1.0), -30.0, 30.0)
        np.testing.assert_array_equal(tau, expected)
        prev = tau
    rt.reset()
    np.testing.assert_array_equal(rt.step(0.0, np.array([0.5, 2.0]), np.zeros(2)), np.clip(rt.tau_cmd, -1.0, 1.0))


def test_one_value_and_the_same_value_per_joint_give_the_same_bits():
    one = {"sensor.q_resolution": 2 * np.pi / 65536, "sensor.noise_q": 1e-5, "sim.t_final": 0.3}
    each = {"sensor.q_resolution": [2 * np.pi / 65536] * 2, "sensor.noise_q": [1e-5, 1e-5], "sim.t_final": 0.3}
    a, b = run(load_config("hardware", one)), run(load_config("hardware", each))
    for name in ("q", "dq", "tau", "q_hat", "dq_hat"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


@pytest.mark.parametrize("key", ["sensor.q_resolution", "sensor.noise_q", "sensor.noise_dq"])
def test_a_per_joint_sensor_list_of_the_wrong_length_is_named(key):
    from fosmc.errors import ConfigError, OptionError

    with pytest.raises((ConfigError, OptionError), match=rf"{key} = \[1e-05, 1e-05, 1e-05\] is out of range: "
                                                        r"must be one value or 2 \(one per joint\)"):
        run(load_config("paper", {key: [1e-5] * 3, "sim.t_final": 0.01}))
    with pytest.raises((ConfigError, OptionError), match=key):
        load_config("paper", {key: [1e-5, -1.0]})
