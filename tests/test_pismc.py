"""The passivity-based fractional integral SMC (pismc): against a numpy implementation over whole
runs, its order-1 case against the integer-order integral SMC written out, the passivity
property, the Slotine-Li pass against Pinocchio, every engine and RealTimeController, the keys."""

from pathlib import Path

import numpy as np
import pytest

import fosmc.fractional as fr
from extras import require
from fosmc.build import build_scenario
from fosmc.config import load_config
from fosmc.errors import ConfigError
from fosmc.realtime import RealTimeController
from fosmc.simulate import simulate

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
BASE = {"controller.kind": "pismc", "sim.t_final": 1.0}
GAINS = {"controller.lambda1": [20.0, 15.0], "controller.lambda2": [100.0, 60.0], "controller.kd": [200.0, 150.0],
         "controller.switching_gain": [10.0, 5.0], "controller.phi": [0.05, 0.1]}


def _law_numpy(r, nominal, h, g, D):
    """tau of every sample from the run's own measured state and reference, written out: e, the
    integral I_k = h sum_(m<=k) D_m, s, q'_r, q''_r and M0 q''_r + C0 q'_r + g0 - kd s - rho sat(s/phi)."""
    l1, l2, kd, rho, phi = (np.asarray(g[k], float) for k in ("lambda1", "lambda2", "kd", "switching_gain", "phi"))
    e, de = r.q - r.qd, r.dq - r.dqd
    I = h * np.cumsum(D, axis=0)
    s = de + l1 * e + l2 * I
    dqr = r.dqd - l1 * e - l2 * I
    tau = np.empty_like(e)
    for k in range(e.shape[0]):
        ar = r.ddqd_exact[k] - l1 * de[k] - l2 * D[k]
        q, dq = r.q[k], r.dq[k]
        tau[k] = (nominal.mass_matrix(q) @ ar + nominal.coriolis_matrix(q, dq) @ dqr[k] + nominal.gravity(q)
                  - kd * s[k] - rho * np.clip(s[k] / phi, -1, 1))
    return tau, s


SINE = {"reference.kind": "sinusoid", "reference.offset": [0.5, 1.8], "reference.amplitude": [0.3, 0.2],
        "reference.frequency": [0.5, 0.8], "reference.phase": [0.0, 1.0]}


def _exact_ddqd(cfg, t):
    a, f, ph = (np.asarray(cfg.reference.model_dump()[k], float) for k in ("amplitude", "frequency", "phase"))
    w = f  # rad/s: q_d = offset + amplitude sin(frequency t + phase)
    return -a * w ** 2 * np.sin(w * t[:, None] + ph)


@pytest.mark.parametrize("order", [1.0, 0.7, 0.4])
def test_a_whole_run_equals_the_law_written_out_in_numpy(order):
    h = 1e-4
    cfg = load_config("paper", {**BASE, **GAINS, **SINE, "controller.order": order,
                                **({"controller.fractional_method": "gl-direct"} if order < 1 else {})})
    sc = build_scenario(cfg)
    r = simulate(sc)
    object.__setattr__(r, "ddqd_exact", _exact_ddqd(cfg, r.t))
    e = r.q - r.qd
    # D^(1 - lambda) e: the full-memory Grunwald-Letnikov sum, offline by FFT (another implementation)
    D = e if order == 1.0 else fr.derivative(e, 1.0 - order, h, method="gl-direct")
    tau, s = _law_numpy(r, sc.controller.nominal, h, cfg.controller.model_dump(), D)
    np.testing.assert_allclose(r.s, s, rtol=0, atol=1e-12 * np.abs(s).max())
    np.testing.assert_allclose(r.tau, tau, rtol=0, atol=1e-12 * np.abs(tau).max())


def test_order_one_is_the_integer_order_integral_smc():
    """lambda = 1 against integral SMC written out on its own: I = h sum e, no fractional operator,
    tau = M0 (q''_d - L1 e' - L2 e) + C0 (q'_d - L1 e - L2 I) + g0 - kd s - rho sat(s/phi)."""
    h = 1e-4
    cfg = load_config("paper", {**BASE, **SINE, "controller.order": 1.0})
    sc = build_scenario(cfg)
    r = simulate(sc)
    arm, g = sc.controller.nominal, cfg.controller.model_dump()
    ddqd = _exact_ddqd(cfg, r.t)
    integral = np.zeros(2)
    for k in range(r.t.size):
        e, de = r.q[k] - r.qd[k], r.dq[k] - r.dqd[k]
        integral = integral + h * e
        s = de + g["lambda1"] * e + g["lambda2"] * integral
        a = ddqd[k] - g["lambda1"] * de - g["lambda2"] * e
        v = r.dqd[k] - g["lambda1"] * e - g["lambda2"] * integral
        tau = (arm.mass_matrix(r.q[k]) @ a + arm.coriolis_matrix(r.q[k], r.dq[k]) @ v + arm.gravity(r.q[k])
               - g["kd"] * s - g["switching_gain"] * np.clip(s / g["phi"], -1, 1))
        np.testing.assert_allclose(r.tau[k], tau, rtol=0, atol=1e-12 * (1 + np.abs(tau).max()))
        np.testing.assert_allclose(r.s[k], s, rtol=0, atol=1e-12 * (1 + np.abs(s).max()))


@pytest.mark.parametrize("order", [1.0, 0.6])
def test_the_storage_function_never_grows_with_an_exact_model(order):
    """Exact model, no disturbance, rho = 0: V = s^T M s / 2 is non-increasing along the run."""
    cfg = load_config("paper", {**BASE, "sim.t_final": 2.0, "controller.nominal_masses": [0.5, 1.5],
                                "disturbance.kind": "none", "controller.switching_gain": 0.0, "controller.order": order})
    sc = build_scenario(cfg)
    r = simulate(sc)
    arm = sc.plant.model
    V = np.array([0.5 * s @ arm.mass_matrix(q) @ s for q, s in zip(r.q, r.s)])
    assert V[0] > 1.0 and V[-1] < 1e-9 * V[0]
    assert np.all(np.diff(V) <= 1e-12 * V[0])


@pytest.mark.parametrize("urdf", ["arm6/arm6.urdf", "scara-faults/scara.urdf", "arm3/arm3.urdf"])
def test_the_slotine_li_pass_is_pinocchios_m_a_plus_c_v_plus_g(urdf):
    pin = require("pinocchio")
    from fosmc.models.pinocchio_model import PinocchioModel
    from fosmc.models.tree_kernels import tree_coriolis, tree_passivity

    model = PinocchioModel.from_urdf(EXAMPLES / urdf)
    p, pm = model.tree().compiled_form.params, model.pin_model
    data = pm.createData()
    rng = np.random.default_rng(0)
    for _ in range(40):
        q, v, vr, ar = (rng.normal(size=model.n) * rng.choice([0.1, 1.0, 3.0]) for _ in range(4))
        cfg = model.configuration(q)
        M = pin.crba(pm, data, cfg)
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(pm, data, cfg, v)
        expected = M @ ar + C @ vr + pin.computeGeneralizedGravity(pm, data, cfg)
        out, Cout = np.empty(model.n), np.empty((model.n, model.n))
        tree_passivity(p, q, v, vr, ar, out)
        tree_coriolis(p, q, v, Cout)
        np.testing.assert_allclose(out, expected, rtol=0, atol=1e-12 * (1 + np.abs(expected).max()))
        np.testing.assert_allclose(Cout, C, rtol=0, atol=1e-12 * (1 + np.abs(C).max()))
        # the compiled model's coriolis_matrix is the kernel's, and C dq is b - g
        np.testing.assert_array_equal(model.tree().coriolis_matrix(q, v), Cout)


def test_the_two_link_coriolis_kernel_is_the_closed_form():
    from fosmc.models import TwoLinkArm
    from fosmc.models.two_link import two_link_coriolis
    from numba import njit

    arm = TwoLinkArm()
    call = njit(lambda p, q, dq, C: two_link_coriolis(p, q, dq, C))
    rng = np.random.default_rng(1)
    for _ in range(30):
        q, dq = rng.normal(size=2), rng.normal(size=2)
        C = np.empty((2, 2))
        call(arm.packed, q, dq, C)
        np.testing.assert_allclose(C, arm.coriolis_matrix(q, dq), rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(C @ dq, arm.bias(q, dq) - arm.gravity(q), rtol=1e-13, atol=1e-13)


def test_engines_and_the_real_time_controller_agree():
    cfg = load_config("paper", {**BASE, **GAINS, "controller.order": 0.7, "sim.t_final": 0.3})
    sc = build_scenario(cfg)
    a, b = simulate(sc), simulate(sc, engine="python")
    for name in ("q", "tau", "s"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    rt = RealTimeController.from_config(cfg)
    taus = np.array([rt.step(t, q, dq).copy() for t, q, dq in zip(a.t, a.q, a.dq)])
    np.testing.assert_array_equal(taus, a.tau)


@pytest.mark.filterwarnings("ignore::fosmc.errors.ConfigWarning")  # arm6's AFoIFxTSM gains, unread here
def test_a_urdf_arm_compiled_and_pinocchio_driven():
    require("pinocchio")
    base = str(EXAMPLES / "arm6" / "config.toml")
    urdf = {"plant.kind": "pinocchio", "plant.model": str(EXAMPLES / "arm6" / "arm6.urdf")}
    runs = [simulate(build_scenario(load_config(base, {**urdf, "controller.kind": "pismc", "sim.t_final": 0.3,
                                                       "controller.order": 0.8, "plant.dynamics": d,
                                                       # the wrist's inertia is 1e-3 of the paper arm's
                                                       "controller.kd": 2.0, "controller.switching_gain": 0.2,
                                                       "controller.lambda1": 10.0, "controller.lambda2": 25.0})))
            for d in ("compiled", "engine")]
    np.testing.assert_allclose(runs[0].tau, runs[1].tau, rtol=0, atol=1e-8 * np.abs(runs[0].tau).max())
    assert runs[0].info.engine == "compiled" and runs[1].info.engine == "python"


def test_the_box_stops_the_integral_of_a_clipped_joint():
    cfg = load_config("paper", {**BASE, "actuator.torque_limit": 30.0, "sim.t_final": 0.5})
    sc = build_scenario(cfg)
    r = simulate(sc)
    # the law clips its own command (so tau_cmd is tau); the clipped samples are those on the box
    clipped = np.abs(r.tau) == 30.0
    assert np.all(np.abs(r.tau) <= 30.0) and clipped.sum() > 100 and (~clipped).sum() > 100
    g, h = cfg.controller.model_dump(), 1e-4
    e, de = r.q - r.qd, r.dq - r.dqd
    held = (r.s - de - g["lambda1"] * e) / g["lambda2"]  # the integral in s at each sample
    integral = np.zeros(2)
    for k in range(r.t.size):  # advanced by h e_k, and kept only where the torque was not clipped
        advanced = integral + h * e[k]
        np.testing.assert_allclose(held[k], advanced, rtol=1e-9, atol=1e-13)
        integral = np.where(clipped[k], integral, advanced)


@pytest.mark.parametrize(("overrides", "match"), [
    ({"controller.order": 0.0}, r"controller.order = 0.0 .*0 < order <= 1"),
    ({"controller.order": 1.5}, r"controller.order = 1.5"),
    ({"controller.kd": [1.0, 2.0, 3.0]}, r"controller.kd = \[1.0, 2.0, 3.0\]: needs one value or 2"),
    ({"controller.phi": 0.0}, r"controller.phi = 0.0"),
    ({"controller.switching_gain": -1.0}, r"controller.switching_gain = -1.0"),
    ({"controller.fractional_memory": 0.5}, r"controller.fractional_memory = 0.5"),
])
def test_bad_keys_are_refused(overrides, match):
    with pytest.raises(ConfigError, match=match):
        build_scenario(load_config("paper", {**BASE, **overrides}))


def test_the_c_export_says_it_has_no_pismc(tmp_path):
    from fosmc.c_export import prepare

    with pytest.raises(ConfigError, match=r"controller.kind = 'pismc' runs pismc_step, which the C runtime"):
        prepare(load_config("paper", BASE))
