"""A control law is one module plus one registry line: a toy law defined here (its gains, its
config keys, its kernel) runs in the compiled and Python engines and in RealTimeController, and
the registry's rules for config keys hold for it and for the built-in laws."""

import enum
import warnings
from dataclasses import dataclass

import numpy as np
import pytest

from extras import EXAMPLES, require
from fosmc._lazy import lazy_module
from fosmc.build import build_scenario, run
from fosmc.config import load_config
from fosmc.controllers import registry
from fosmc.controllers.gains import check_range
from fosmc.controllers.law import Controller
from fosmc.errors import ConfigError, ConfigWarning
from fosmc.realtime import RealTimeController

K = lazy_module("fosmc.controllers.blocks")


# --- the toy law: computed torque with PD, tau = M0 (qdd_d - kd e1' - kp e1) + b0 -------------
@dataclass(frozen=True)
class ToyGains:
    kp: float = 400.0
    kd: float = 40.0

    def __post_init__(self) -> None:
        check_range("kp", self.kp, 0.0)
        check_range("kd", self.kd, 0.0)


class ToyParams(enum.IntEnum):
    GAINS = 0


class ToyState(enum.IntEnum):
    W = 0  # (n,) M0's multiplier
    COUNTER = 1


def toy_step(P, L, S, X):
    n = L[0]
    q, dq, qd, dqd, ddqd, M0, b0, tau, s, e2, xi = K.io(X, n)
    g = K.param(P, L, ToyParams.GAINS)
    w = K.state(S, L, ToyState.W)
    counter = K.state(S, L, ToyState.COUNTER)
    kp, kd = g[0], g[1]
    for i in range(n):
        e, de = q[i] - qd[i], dq[i] - dqd[i]
        s[i] = de + kp / kd * e
        e2[i] = np.nan
        w[i] = kd * de + kp * e - ddqd[i]  # tau = b0 - M0 w
    K.apply_mass(M0, b0, w, tau)
    for k in range(3):
        xi[k] = 0.0
    counter[0] += 1.0


class ToyPD(Controller):
    kind = "toy_pd"
    label = "toy PD"
    kernel = staticmethod(toy_step)

    def __init__(self, nominal, gains: ToyGains = ToyGains(), *, control_dt: float, horizon: float):
        super().__init__(nominal, control_dt=control_dt, horizon=horizon)
        self.gains = gains

    @classmethod
    def from_config(cls, keys):
        return {"gains": keys.build(ToyGains)}

    def parameters(self):
        return {ToyParams.GAINS: np.array([self.gains.kp, self.gains.kd])}

    def initial_state(self):
        return {ToyState.W: np.zeros(self.n), ToyState.COUNTER: np.zeros(1)}


@pytest.fixture
def toy():
    registry.register(ToyPD)
    yield ToyPD
    registry.unregister(ToyPD.kind)


def _toy_config(**extra):
    return load_config("paper", {"controller.kind": "toy_pd", "controller.kp": 225.0, "controller.kd": 30.0,
                                 "sim.t_final": 0.5, **extra})


def test_a_registered_law_runs_in_every_engine(toy):
    cfg = _toy_config()
    compiled, python = run(cfg, engine="compiled"), run(cfg, engine="python")
    assert compiled.info.engine == "compiled" and python.info.engine == "python" and compiled.info.label == "toy PD"
    for name in ("q", "dq", "tau", "s", "xi"):
        np.testing.assert_array_equal(getattr(compiled, name), getattr(python, name), err_msg=name)
    assert np.all(np.isnan(compiled.e2))
    # the torques are the computed-torque law, written independently with the nominal model in numpy
    sc = build_scenario(cfg)
    nom = sc.controller.nominal
    r = compiled
    ddqd = np.array([sc.reference.evaluate(np.array([t]))[2][0] for t in r.t[:200]])
    for k in range(200):
        e, de = r.q[k] - r.qd[k], r.dq[k] - r.dqd[k]
        expected = nom.mass_matrix(r.q[k]) @ (ddqd[k] - 30.0 * de - 225.0 * e) + nom.bias(r.q[k], r.dq[k])
        np.testing.assert_allclose(r.tau[k], expected, rtol=1e-12, atol=1e-9)
    # and it tracks: with a 25 % model error and the paper's disturbance, PD keeps a small steady error
    assert np.abs(r.e1[-1]).max() < 0.05 * np.abs(r.e1[0]).max()


def test_a_registered_law_runs_in_the_real_time_controller(toy):
    cfg = _toy_config(**{"sim.t_final": 0.1})
    ref = run(cfg)
    sc = build_scenario(cfg)
    rt = RealTimeController(sc.controller, sc.reference)
    taus = np.array([rt.step(ref.t[k], ref.q[k].copy(), ref.dq[k].copy()).copy() for k in range(ref.t.size)])
    np.testing.assert_array_equal(taus, ref.tau)
    assert rt.steps == ref.t.size


def test_a_registered_law_checks_its_own_keys(toy):
    with pytest.raises(ConfigError, match=r"controller.kp = -1.0 is out of range: must satisfy 0.0 < kp"):
        _toy_config(**{"controller.kp": -1.0})
    with pytest.raises(ConfigError, match=r"controller.kpp: unknown key \(allowed here: .*kp.*\)"):
        _toy_config(**{"controller.kpp": 1.0})
    with pytest.warns(ConfigWarning, match=r"controller.kind = 'afoifxtsm' \(AFoIFxTSM\) does not read controller.kp = 225.0"):
        _toy_config(**{"controller.kind": "afoifxtsm"})
    with pytest.raises(ConfigError, match="'toy_pd'"):  # the registered kind is listed
        _toy_config(**{"controller.kind": "pid"})
    with pytest.raises(ConfigError, match="already taken"):
        registry.register(type("Other", (ToyPD,), {}))


def test_the_registry_forgets_an_unregistered_law(toy):
    registry.unregister(ToyPD.kind)
    with pytest.raises(ConfigError, match=r"controller.kind = 'toy_pd'"):
        _toy_config()
    registry.register(ToyPD)


# --- the rules for config keys, on the built-in laws ------------------------------------------
@pytest.mark.parametrize("kind", registry.BUILTIN)
def test_switching_kind_on_the_paper_config_works_silently(kind):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cfg = load_config("paper", {"controller.kind": kind, "sim.t_final": 0.05})
        r = run(cfg)
    assert r.status == "ok" and r.info.warnings == ()


def test_an_ignored_key_is_a_warning_naming_the_key_and_the_law():
    with pytest.warns(ConfigWarning) as caught:
        cfg = load_config("paper", {"controller.kind": "aftfosmc", "controller.sigma3": 0.3, "controller.mu22": 1.2})
    (w,) = caught
    assert "controller.kind = 'aftfosmc' (AFTFOSMC (R-B)) does not read" in str(w.message)
    assert "controller.sigma3 = 0.3" in str(w.message) and "controller.mu22 = 1.2" in str(w.message)
    assert cfg.warnings == (str(w.message),)


def test_the_baseline_reads_its_own_keys_and_the_old_spelling_gives_the_same_numbers():
    old = load_config("paper", {"controller.kind": "aftfosmc", "controller.mu1": 8.0, "controller.beta": 0.95,
                                "controller.sigma5": 80.0, "sim.t_final": 0.2})
    new = load_config("paper", {"controller.kind": "aftfosmc", "controller.lam": 8.0, "controller.alpha": 0.95,
                                "controller.k1": 80.0, "sim.t_final": 0.2})
    a, b = run(old), run(new)
    np.testing.assert_array_equal(a.tau, b.tau)
    g = build_scenario(new).controller.gains
    assert (g.lam, g.alpha, g.k1, g.gamma, g.k2, g.rho) == (8.0, 0.95, 80.0, 0.9, 10.0, 0.5)
    # its own key wins over the old spelling, which then has no effect: a warning
    with pytest.warns(ConfigWarning, match="does not read controller.mu1 = 5.0"):
        both = load_config("paper", {"controller.kind": "aftfosmc", "controller.lam": 8.0, "controller.mu1": 5.0})
    assert build_scenario(both).controller.gains.lam == 8.0


def test_every_law_key_has_one_default():
    """A key read by several laws (or as an older spelling) means one thing: the same default."""
    defaults: dict = {}
    for kind in registry.kinds():
        for key, info in registry.law_keys(kind).keys.items():
            assert defaults.setdefault(key, info.default) == info.default, (kind, key)


def toy_coriolis_step(P, L, S, X):
    """toy_step, plus C0 (q'_d - q'): a registered law that reads the nominal Coriolis matrix."""
    n = L[0]
    q, dq, qd, dqd, ddqd, M0, b0, tau, s, e2, xi = K.io(X, n)
    g = K.param(P, L, ToyParams.GAINS)
    w = K.state(S, L, ToyState.W)
    for i in range(n):
        e, de = q[i] - qd[i], dq[i] - dqd[i]
        s[i] = de + g[0] / g[1] * e
        e2[i] = np.nan
        w[i] = g[1] * de + g[0] * e - ddqd[i]
    K.apply_mass(M0, b0, w, tau)
    for k in range(3):
        xi[k] = 0.0
    C0 = K.coriolis_matrix(X, n)
    for i in range(n):
        for j in range(n):
            tau[i] += C0[i, j] * (dqd[j] - dq[j])


class ToyPassivity(ToyPD):
    kind = "toy_passivity"
    label = "toy PD with C0 feedforward"
    kernel = staticmethod(toy_coriolis_step)
    uses_coriolis = True


@pytest.mark.parametrize("plant", ["two_link", "urdf"])
def test_a_registered_law_reads_the_coriolis_matrix_in_every_engine(plant):
    """uses_coriolis gives a registered law C0 (K.coriolis_matrix): compiled loop, Python-driven
    engine (a Python-evaluated nominal model for the URDF) and RealTimeController agree, and the
    term is the nominal model's C0 (q'_d - q')."""
    registry.register(ToyPassivity)
    try:
        extra = {}
        if plant == "urdf":
            require("pinocchio")
            arm = EXAMPLES / "arm3"
            extra = {"plant.kind": "pinocchio", "plant.model": str(arm / "arm3.urdf"), "initial.q0": [0.2, -0.3, 0.8],
                     "initial.dq0": [0.0, 0.0, 0.0], "reference.kind": "constant", "reference.value": [0.3, -0.2, 0.9],
                     "disturbance.kind": "none"}
        cfg = load_config("paper", {"controller.kind": "toy_passivity", "controller.kp": 225.0, "controller.kd": 30.0,
                                    "sim.t_final": 0.2, **extra})
        a = run(cfg, engine="compiled")
        engine = run(cfg.with_overrides({"plant.dynamics": "engine"}) if plant == "urdf" else cfg, engine="python")
        np.testing.assert_allclose(engine.tau, a.tau, rtol=0, atol=1e-9 * np.abs(a.tau).max())
        sc = build_scenario(cfg)
        nom = sc.controller.nominal
        base = ToyPD(nom, sc.controller.gains, control_dt=sc.spec.control_dt, horizon=1.0)  # the same law without C0
        for k in range(0, a.t.size, 37):
            term = nom.coriolis_matrix(a.q[k], a.dq[k]) @ (a.dqd[k] - a.dq[k])
            out = sc.controller.step(sc.controller.init_state(), a.q[k], a.dq[k], a.qd[k], a.dqd[k],
                                     sc.reference.evaluate(np.array([a.t[k]]))[2][0])
            pd = base.step(base.init_state(), a.q[k], a.dq[k], a.qd[k], a.dqd[k],
                           sc.reference.evaluate(np.array([a.t[k]]))[2][0])
            np.testing.assert_allclose(out.tau - pd.tau, term, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(out.tau, a.tau[k], rtol=1e-12, atol=1e-12)
        rt = RealTimeController(sc.controller, sc.reference)
        taus = np.array([rt.step(a.t[k], a.q[k].copy(), a.dq[k].copy()).copy() for k in range(a.t.size)])
        np.testing.assert_array_equal(taus, a.tau)
    finally:
        registry.unregister(ToyPassivity.kind)
