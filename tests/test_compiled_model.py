"""Closed-form models written to the kernel interface run in the model-generic compiled loop."""

import numpy as np
import pytest

from fosmc._jit import kernel
from fosmc.config import load_config
from fosmc.controllers import AFoIFxTSM
from fosmc.disturbances import make_disturbance
from fosmc.models import CompiledModel, TwoLinkArm, forward_dynamics
from fosmc.models.two_link import two_link_mass_bias
from fosmc.plants import CompiledPlant
from fosmc.references import make_reference
from fosmc.build import build_scenario
from loops import loop


@kernel
def pendulum(p, q, dq, M, b):
    """Point mass m on a massless rod l, angle from the horizontal: p = [m, l, g, viscous]."""
    M[0, 0] = p[0] * p[1] * p[1]
    b[0] = p[0] * p[2] * p[1] * np.cos(q[0]) + p[3] * dq[0]


def test_compiled_model_python_api_matches_the_closed_form_arm():
    arm = TwoLinkArm()
    cm = CompiledModel(two_link_mass_bias, arm.packed, 2)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q, dq = rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2)
        np.testing.assert_array_equal(cm.mass_matrix(q), arm.mass_matrix(q))
        np.testing.assert_array_equal(cm.bias(q, dq), arm.bias(q, dq))
        np.testing.assert_array_equal(cm.gravity(q), arm.gravity(q))
        np.testing.assert_allclose(cm.coriolis_matrix(q, dq), arm.coriolis_matrix(q, dq), atol=1e-8)


def test_generic_loop_on_the_paper_scenario():
    cfg = load_config("paper", {"sim.t_final": 0.3})
    sc = build_scenario(cfg)
    true = CompiledModel(two_link_mass_bias, sc.true_model.packed, 2)
    nominal = CompiledModel(two_link_mass_bias, sc.controller.nominal.packed, 2)
    ctrl = AFoIFxTSM(nominal, control_dt=cfg.sim.dt, horizon=cfg.sim.t_final)
    kw = dict(plant_dt=cfg.sim.dt, t_final=cfg.sim.t_final, q0=cfg.initial.q0, dq0=cfg.initial.dq0)
    a = loop(CompiledPlant(true), ctrl, sc.reference, sc.disturbance, engine="compiled", **kw)
    b = loop(CompiledPlant(true), ctrl, sc.reference, sc.disturbance, engine="python", **kw)
    special = loop(sc.plant, sc.controller, sc.reference, sc.disturbance, **kw)
    assert a.info.engine == "compiled"
    np.testing.assert_allclose(a.tau, b.tau, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-12)
    # the two-link loop solves M a = r by Cramer's rule, the generic one by Cholesky
    np.testing.assert_allclose(a.q, special.q, rtol=0, atol=1e-12)


def _pendulum_run(engine, t_final=2.0):
    true = CompiledModel(pendulum, [1.2, 0.8, 9.81, 0.05], 1)
    nominal = CompiledModel(pendulum, [1.0, 0.8, 9.81, 0.0], 1)
    ref = make_reference("sinusoid", 1, offset=[0.3], amplitude=[0.5], frequency=[2.0], phase=[0.0])
    dist = make_disturbance("constant", 1, value=[0.2])
    ctrl = AFoIFxTSM(nominal, control_dt=1e-4, horizon=t_final)
    return loop(CompiledPlant(true), ctrl, ref, dist, plant_dt=1e-4, t_final=t_final, q0=[0.0], dq0=[0.0],
                    engine=engine)


def test_a_one_joint_model_written_to_the_kernel_interface():
    a, b = _pendulum_run("compiled"), _pendulum_run("python")
    np.testing.assert_allclose(a.tau, b.tau, rtol=1e-12, atol=1e-12)
    assert abs(a.e1[-1, 0]) < 1e-4 and np.max(np.abs(a.e1[a.t > 1.0])) < 1e-3


def test_generic_rk4_matches_an_adaptive_ode_solver():
    from scipy.integrate import solve_ivp

    model = CompiledModel(pendulum, [1.2, 0.8, 9.81, 0.05], 1)
    tau = np.array([3.0])
    rhs = lambda t, x: np.concatenate([x[1:], forward_dynamics(model, x[:1], x[1:], tau)])  # noqa: E731
    exact = solve_ivp(rhs, (0, 1.0), [0.2, 0.0], rtol=1e-12, atol=1e-12).y[:, -1]
    plant = CompiledPlant(model)
    q, dq = np.array([0.2]), np.array([0.0])
    for _ in range(1000):
        qn, dqn = np.empty(1), np.empty(1)
        plant.step(q, dq, tau, np.zeros((3, 1)), 1e-3, qn, dqn)
        q, dq = qn, dqn
    np.testing.assert_allclose([q[0], dq[0]], exact, atol=1e-10)


def test_compiled_model_rejects_wrong_joint_names():
    with pytest.raises(ValueError, match="joint_names must have 1 entries"):
        CompiledModel(pendulum, [1, 1, 9.81, 0], 1, ("a", "b"))
