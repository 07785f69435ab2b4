"""Friction the controller knows (controller.nominal_viscous, nominal_coulomb,
nominal_coulomb_smoothing): in the nominal model's bias, so every law that uses b0 feeds it
forward; against the closed forms written out, in both engines, RealTimeController, refused
where the nominal model cannot carry it."""

from pathlib import Path

import numpy as np
import pytest

from extras import require
from fosmc.build import build_scenario, run
from fosmc.config import load_config
from fosmc.errors import ConfigError
from fosmc.models import TwoLinkArm
from fosmc.realtime import RealTimeController

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
FRICTION = {"controller.nominal_viscous": [0.5, 0.2], "controller.nominal_coulomb": [2.0, 1.0],
            "controller.nominal_coulomb_smoothing": 0.05}


def _friction(v, viscous, coulomb, eps):
    return np.asarray(viscous) * v + np.asarray(coulomb) * np.tanh(v / np.asarray(eps))


def test_the_two_link_nominal_carries_the_friction():
    nominal = build_scenario(load_config("paper", FRICTION)).controller.nominal
    bare = TwoLinkArm().with_masses((0.4, 1.2))
    rng = np.random.default_rng(0)
    for _ in range(30):
        q, v = rng.normal(size=2), rng.normal(size=2) * rng.choice([0.02, 1.0])
        np.testing.assert_allclose(nominal.bias(q, v), bare.bias(q, v) + _friction(v, [0.5, 0.2], [2.0, 1.0], 0.05),
                                   rtol=0, atol=1e-12)
    # the sign model when eps = 0, and nothing at all by default
    sign = build_scenario(load_config("paper", FRICTION | {"controller.nominal_coulomb_smoothing": 0.0}))
    v = np.array([0.01, -0.2])
    np.testing.assert_allclose(sign.controller.nominal.bias(np.zeros(2), v) - bare.bias(np.zeros(2), v),
                               np.array([0.5, 0.2]) * v + np.array([2.0, 1.0]) * np.sign(v), rtol=0, atol=1e-13)
    assert build_scenario(load_config("paper")).controller.nominal.friction.active is False


@pytest.mark.parametrize("dynamics", ["compiled", "engine"])
def test_a_urdf_nominal_carries_the_friction(dynamics):
    pin = require("pinocchio")
    cfg = load_config(str(EXAMPLES / "arm6" / "config.toml"),
                      {"plant.kind": "pinocchio", "plant.model": str(EXAMPLES / "arm6" / "arm6.urdf"),
                       "plant.dynamics": dynamics, "controller.nominal_viscous": 0.3,
                       "controller.nominal_coulomb": 0.1, "controller.nominal_coulomb_smoothing": 0.02})
    nominal = build_scenario(cfg).controller.nominal
    m, d = nominal.pin_model, nominal.pin_model.createData()
    rng = np.random.default_rng(1)
    for _ in range(20):
        q, v = rng.normal(size=6), rng.normal(size=6) * rng.choice([0.01, 1.0])
        exact = pin.nonLinearEffects(m, d, nominal.configuration(q), v) + _friction(v, 0.3, 0.1, 0.02)
        np.testing.assert_allclose(nominal.bias(q, v), exact, rtol=0, atol=1e-12 * (1 + np.abs(exact).max()))


def test_feeding_the_known_friction_forward_removes_its_error():
    """Computed torque on an exactly known arm with friction: the feedforward cancels it."""
    exact = {"controller.kind": "ctc", "controller.nominal_masses": [0.5, 1.5], "disturbance.kind": "none",
             "uncertainty.viscous": [0.5, 0.2], "uncertainty.coulomb": [2.0, 1.0],
             "uncertainty.coulomb_smoothing": 0.05, "sim.t_final": 2.0}
    blind, known = run(load_config("paper", exact)), run(load_config("paper", exact | FRICTION))
    late = blind.t >= 1.0
    worst_blind, worst_known = np.abs(blind.e1[late]).max(), np.abs(known.e1[late]).max()
    assert worst_blind > 1e-4 and worst_known < 1e-3 * worst_blind


def test_both_engines_and_the_realtime_controller_feed_it_forward_alike():
    cfg = load_config("paper", FRICTION | {"sim.t_final": 0.2})
    a, b = run(cfg, engine="compiled"), run(cfg, engine="python")
    for name in ("q", "dq", "tau", "s"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    sc = build_scenario(cfg)
    rt = RealTimeController(sc.controller, sc.reference)
    h = cfg.sim.dt
    q, dq = np.array(cfg.initial.q0), np.array(cfg.initial.dq0)
    td = sc.disturbance.evaluate(np.arange(2 * 2000 + 1) * (h / 2))
    for k in range(2000):
        tau = rt.step(k * h, q, dq).copy()
        np.testing.assert_allclose(tau, a.tau[k], rtol=1e-12, atol=1e-12)
        qn, dqn = np.empty(2), np.empty(2)
        sc.plant.step(q, dq, tau, td[2 * k : 2 * k + 3], h, qn, dqn)
        q, dq = qn, dqn


def test_what_cannot_carry_it_is_refused_by_name():
    with pytest.raises(ConfigError, match=r"controller.nominal_coulomb = \[1.0, 2.0, 3.0\] is out of range: must be "
                                          r"one value or 2 \(one per joint\)"):
        build_scenario(load_config("paper", {"controller.nominal_coulomb": [1.0, 2.0, 3.0]}))
    with pytest.raises(ConfigError, match="nominal_coulomb"):
        load_config("paper", {"controller.nominal_coulomb": -1.0})
    require("mujoco")
    with pytest.raises(ConfigError, match=r"the nominal model \(MujocoModel\) has no friction model"):
        build_scenario(load_config(str(EXAMPLES / "arm6" / "config.toml"), {"controller.nominal_coulomb": 0.1}))


def _urdf_with_dynamics(tmp_path, damping, friction):
    """arm6 with a <dynamics> element on every joint."""
    text = (EXAMPLES / "arm6" / "arm6.urdf").read_text()
    text = text.replace("</joint>", f'<dynamics damping="{damping}" friction="{friction}"/></joint>')
    path = tmp_path / "arm6-dynamics.urdf"
    path.write_text(text)
    return path


def test_the_urdf_dynamics_element_is_read_into_both_models(tmp_path):
    pin = require("pinocchio")
    urdf = _urdf_with_dynamics(tmp_path, 0.7, 0.25)
    over = {"plant.kind": "pinocchio", "plant.model": str(urdf), "uncertainty.viscous": 0.1, "uncertainty.coulomb": 0.0,
            "controller.nominal_coulomb": 0.05}
    cfg = load_config(str(EXAMPLES / "arm6" / "config.toml"), over | {"plant.model_friction": True})
    sc = build_scenario(cfg)
    plant, nominal = sc.plant.model, sc.controller.nominal
    m = pin.buildModelFromUrdf(str(urdf))
    d = m.createData()
    rng = np.random.default_rng(2)
    for _ in range(10):
        q, v = rng.normal(size=6), rng.normal(size=6)
        # the nominal: the file's friction plus controller.nominal_coulomb
        exact = pin.nonLinearEffects(m, d, nominal.configuration(q), v) + 0.7 * v + (0.25 + 0.05) * np.sign(v)
        np.testing.assert_allclose(nominal.bias(q, v), exact, rtol=0, atol=1e-12 * (1 + np.abs(exact).max()))
    assert plant.friction.viscous == pytest.approx((0.8,) * 6) and plant.friction.coulomb == pytest.approx((0.25,) * 6)
    off = build_scenario(load_config(str(EXAMPLES / "arm6" / "config.toml"), over))  # the file's dynamics ignored
    assert off.controller.nominal.friction.viscous == (0.0,) * 6 and off.plant.model.friction.viscous == (0.1,) * 6
    require("mujoco")
    with pytest.raises(ConfigError, match=r"plant.model_friction = true reads a URDF's <dynamics damping friction>"):
        build_scenario(load_config(str(EXAMPLES / "arm6" / "config.toml"), {"plant.model_friction": True}))
