"""Control laws against an independent numpy implementation of the paper's equations."""

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

import fosmc.fractional as fr
from fosmc.controllers import (
    AFTFOSMC, AblationController, AblationGains, Adaptation, AFoIFxTSM, AFTFOSMCGains,
    ControllerOptions, FoIFxTSM, KnownBounds, SurfaceGains, t1_bound,
)
from fosmc.errors import GainError, OptionError
from fosmc.models import TwoLinkArm
from fosmc.signed_power import sig_array

H = 1e-3
K = 400
NOMINAL = TwoLinkArm((0.4, 1.2))


class CoupledModel:
    """An n-joint stand-in with a full, configuration-dependent mass matrix (not a physical arm;
    the control laws only use M0 and b0)."""

    def __init__(self, n: int):
        rng = np.random.default_rng(n)
        A = rng.normal(size=(n, n))
        self.n, self._A = n, A @ A.T + n * np.eye(n)

    def mass_matrix(self, q):
        return self._A + np.diag(1.0 + 0.5 * np.cos(q))

    def bias(self, q, dq):
        return 3.0 * np.sin(q) + 0.2 * dq * np.abs(dq) + 0.1 * dq.sum()

    def mass_and_bias(self, q, dq, M, b):
        M[:] = self.mass_matrix(q)
        b[:] = self.bias(q, dq)


def trajectory(seed=0, n=2):
    """Smooth measured and reference signals (not a closed loop: the laws are checked pointwise)."""
    rng = np.random.default_rng(seed)
    t = np.arange(K) * H
    ph = rng.uniform(0, 2 * np.pi, (4, n))
    q = 1.0 + 0.3 * np.sin(2 * t[:, None] + ph[0]) + 0.1 * np.sin(7 * t[:, None] + ph[1])
    dq = 0.6 * np.cos(2 * t[:, None] + ph[0]) + 0.7 * np.cos(7 * t[:, None] + ph[1])
    qd = 1.0 + 0.25 * np.sin(2 * t[:, None] + ph[2])
    dqd = 0.5 * np.cos(2 * t[:, None] + ph[2])
    ddqd = -1.0 * np.sin(2 * t[:, None] + ph[2])
    return t, q, dq, qd, dqd, ddqd


def run_kernel(ctrl):
    _, q, dq, qd, dqd, ddqd = trajectory(n=ctrl.n)
    st = ctrl.init_state()
    outs = [ctrl.step(st, q[k], dq[k], qd[k], dqd[k], ddqd[k]) for k in range(K)]
    return {name: np.array([getattr(o, name) for o in outs]) for name in ("tau", "s", "e2", "xi")}


def nominal_terms(q, dq, model=NOMINAL):
    M = np.array([model.mass_matrix(x) for x in q])
    b = np.array([model.bias(x, v) for x, v in zip(q, dq)])
    return M, b


def euler_estimates(xi0, eta, s, q, dq):
    rates = eta * np.column_stack([np.linalg.norm(s, axis=1), np.linalg.norm(s, axis=1) * np.linalg.norm(q, axis=1),
                                   np.linalg.norm(s, axis=1) * np.linalg.norm(dq, axis=1) ** 2])
    return xi0 + np.vstack([np.zeros(3), np.cumsum(H * rates, axis=0)[:-1]])


def reference_integral_surface(g: SurfaceGains, xi, switch=np.sign, model=NOMINAL):
    """Eqs. (9), (13), (14)/(26) written directly, with N = -M0^-1 b0 - qdd_d by a linear solve."""
    _, q, dq, qd, dqd, ddqd = trajectory(n=model.n)
    e1, de1 = q - qd, dq - dqd
    e2 = de1 + g.mu1 * sig_array(e1, g.mu11) + g.mu2 * sig_array(e1, g.mu22)
    I = fr.integral(e2, 1 - g.beta, H, method="pi-direct")
    D = fr.derivative(e2, g.beta, H, method="pi-direct")
    z1 = cumulative_trapezoid(sig_array(e2, g.alpha1), dx=H, axis=0, initial=0)
    z2 = cumulative_trapezoid(sig_array(e2, g.alpha2), dx=H, axis=0, initial=0)
    s = e2 + g.sigma1 * z1 + g.sigma2 * z2 + g.sigma3 * I
    M, b = nominal_terms(q, dq, model)
    xi_used = xi(s, q, dq)
    tau = np.empty_like(q)
    for k in range(K):
        N = -np.linalg.solve(M[k], b[k]) - ddqd[k]
        with np.errstate(divide="ignore"):
            pw11 = np.where(e1[k] == 0, 0.0, np.abs(e1[k]) ** (g.mu11 - 1))
        inner1 = (N + g.sigma1 * sig_array(e2[k], g.alpha1) + g.sigma2 * sig_array(e2[k], g.alpha2) + g.sigma3 * D[k]
                  + g.mu1 * g.mu11 * pw11 * de1[k] + g.mu2 * g.mu22 * np.abs(e1[k]) ** (g.mu22 - 1) * de1[k])
        rho = xi_used[k, 0] + xi_used[k, 1] * np.linalg.norm(q[k]) + xi_used[k, 2] * np.linalg.norm(dq[k]) ** 2
        inner3 = rho * switch(s[k]) + g.sigma4 * sig_array(s[k], g.gamma1) + g.sigma5 * sig_array(s[k], g.gamma2)
        tau[k] = -M[k] @ inner1 - M[k] @ inner3
    return {"tau": tau, "s": s, "e2": e2, "xi": xi_used}


def assert_close(ours, ref):
    for name in ("s", "xi", "tau"):
        scale = np.abs(ref[name]).max()
        np.testing.assert_allclose(ours[name], ref[name], rtol=0, atol=1e-6 * scale + 1e-12, err_msg=name)


def test_afoifxtsm_matches_the_equations():
    g, a = SurfaceGains(), Adaptation(eta1=5.0, eta2=3.0, eta3=2.0, xi0=(0.1, 0.2, 0.3))
    ours = run_kernel(AFoIFxTSM(NOMINAL, g, a, control_dt=H, horizon=K * H))
    ref = reference_integral_surface(g, lambda s, q, dq: euler_estimates(np.array(a.xi0), a.rates(), s, q, dq))
    assert_close(ours, ref)
    np.testing.assert_allclose(ours["e2"], ref["e2"], atol=1e-13)
    assert ours["xi"][-1, 0] > ours["xi"][0, 0]


@pytest.mark.parametrize("n", [1, 3, 6])
def test_afoifxtsm_matches_the_equations_for_n_joints(n):
    model = CoupledModel(n)
    g, a = SurfaceGains(), Adaptation(eta1=5.0, eta2=3.0, eta3=2.0, xi0=(0.1, 0.2, 0.3))
    ours = run_kernel(AFoIFxTSM(model, g, a, control_dt=H, horizon=K * H))
    ref = reference_integral_surface(g, lambda s, q, dq: euler_estimates(np.array(a.xi0), a.rates(), s, q, dq),
                                     model=model)
    assert ours["tau"].shape == (K, n)
    assert_close(ours, ref)


def test_foifxtsm_uses_fixed_bounds():
    g, b = SurfaceGains(sigma3=0.5, beta=0.7), KnownBounds(0.8, 0.2, 0.05)
    ours = run_kernel(FoIFxTSM(NOMINAL, g, b, control_dt=H, horizon=K * H))
    ref = reference_integral_surface(g, lambda s, q, dq: np.tile(b.values(), (K, 1)))
    assert_close(ours, ref)


@pytest.mark.parametrize("switching", ["sat", "tanh"])
def test_boundary_layer_switching(switching):
    g, a = SurfaceGains(), Adaptation(xi0=(2.0, 0.0, 0.0), eta1=1e-9, eta2=1e-9, eta3=1e-9)
    width = 0.05
    opts = ControllerOptions(switching=switching, boundary_layer=width)
    ours = run_kernel(AFoIFxTSM(NOMINAL, g, a, opts, control_dt=H, horizon=K * H))
    fn = (lambda s: np.clip(s / width, -1, 1)) if switching == "sat" else (lambda s: np.tanh(s / width))
    ref = reference_integral_surface(g, lambda s, q, dq: euler_estimates(np.array(a.xi0), a.rates(), s, q, dq), fn)
    assert_close(ours, ref)


def test_ablation_is_the_surface_without_integral_and_fixed_time_terms():
    ag = AblationGains()
    ours = run_kernel(AblationController(NOMINAL, ag, Adaptation(), control_dt=H, horizon=K * H))
    _, q, dq, qd, dqd, ddqd = trajectory()
    e1, de1 = q - qd, dq - dqd
    e2 = de1 + ag.mu1 * sig_array(e1, ag.mu11)
    s = e2 + ag.sigma3 * fr.integral(e2, 1 - ag.beta, H, method="pi-direct")
    np.testing.assert_allclose(ours["s"], s, atol=1e-6 * np.abs(s).max())


@pytest.mark.parametrize("model", [NOMINAL, CoupledModel(1), CoupledModel(5)], ids=["arm", "n1", "n5"])
def test_aftfosmc_matches_reconstruction_rb(model):
    gb, a = AFTFOSMCGains(), Adaptation(eta1=2.0)
    ours = run_kernel(AFTFOSMC(model, gb, a, control_dt=H, horizon=K * H))
    _, q, dq, qd, dqd, ddqd = trajectory(n=model.n)
    y = sig_array(q - qd, gb.gamma)
    s = dq - dqd + gb.lam * fr.integral(y, 1 - gb.alpha, H, method="pi-direct")
    D = fr.derivative(y, gb.alpha, H, method="pi-direct")
    xi = euler_estimates(np.zeros(3), a.rates(), s, q, dq)
    M, b = nominal_terms(q, dq, model)
    tau = np.empty_like(q)
    for k in range(K):
        N = -np.linalg.solve(M[k], b[k]) - ddqd[k]
        rho = xi[k, 0] + xi[k, 1] * np.linalg.norm(q[k]) + xi[k, 2] * np.linalg.norm(dq[k]) ** 2
        tau[k] = -M[k] @ (N + gb.lam * D[k] + rho * np.sign(s[k]) + gb.k2 * sig_array(s[k], gb.rho) + gb.k1 * s[k])
    assert_close(ours, {"s": s, "xi": xi, "tau": tau})
    assert np.all(np.isnan(ours["e2"]))


def test_caputo_option_changes_only_the_derivative_term():
    g = SurfaceGains()
    rl = run_kernel(AFoIFxTSM(NOMINAL, g, control_dt=H, horizon=K * H))
    cap = run_kernel(AFoIFxTSM(NOMINAL, g, options=ControllerOptions(caputo=True), control_dt=H, horizon=K * H))
    np.testing.assert_array_equal(rl["s"], cap["s"])
    assert np.max(np.abs(rl["tau"] - cap["tau"])) > 1e-3


def test_state_copy_restores_a_run():
    ctrl = AFoIFxTSM(NOMINAL, control_dt=H, horizon=1.0)
    _, q, dq, qd, dqd, ddqd = trajectory()
    st = ctrl.init_state()
    for k in range(50):
        ctrl.step(st, q[k], dq[k], qd[k], dqd[k], ddqd[k])
    saved = st.copy()
    a = [ctrl.step(st, q[k], dq[k], qd[k], dqd[k], ddqd[k]).tau for k in range(50, 60)]
    b = [ctrl.step(saved, q[k], dq[k], qd[k], dqd[k], ddqd[k]).tau for k in range(50, 60)]
    np.testing.assert_array_equal(a, b)


def test_t1_bound_value():
    assert t1_bound(10, 100, 0.5, 1.1, 2) == pytest.approx(0.23784 + 0.10000, abs=2e-4)
    assert AFoIFxTSM(NOMINAL, control_dt=1e-4, horizon=1.0).t1_bound() == pytest.approx(0.3378, abs=1e-4)
    assert AFTFOSMC(NOMINAL, control_dt=1e-4, horizon=1.0).t1_bound() is None


@pytest.mark.parametrize(("make", "match"), [
    (lambda: SurfaceGains(beta=1.0), r"gain beta = 1.0 is out of range: must satisfy 0.0 < beta < 1.0"),
    (lambda: SurfaceGains(alpha1=1.2), r"gain alpha1 = 1.2 .* 0.0 < alpha1 < 1.0"),
    (lambda: SurfaceGains(alpha2=0.9), r"gain alpha2 = 0.9 .* 1.0 < alpha2"),
    (lambda: SurfaceGains(mu22=1.0), r"gain mu22 = 1.0 .* 1.0 < mu22"),
    (lambda: SurfaceGains(gamma1=0.0), r"gain gamma1 = 0.0 .* 0.0 < gamma1 < 1.0"),
    (lambda: SurfaceGains(gamma2=1.0), r"gain gamma2 = 1.0"),
    (lambda: SurfaceGains(sigma4=-1.0), r"gain sigma4 = -1.0 .* 0.0 < sigma4"),
    (lambda: SurfaceGains(sigma3=float("nan")), r"gain sigma3 = nan"),
    (lambda: Adaptation(eta2=0.0), r"gain eta2 = 0.0 .* 0.0 < eta2"),
    (lambda: Adaptation(xi0=(0.0, -1.0, 0.0)), r"gain xi0\[1\] = -1.0 .* 0.0 <= xi0\[1\]"),
    (lambda: KnownBounds(xi1=-0.1), r"gain xi1 = -0.1"),
    (lambda: AFTFOSMCGains(gamma=1.5), r"gain gamma = 1.5"),
    (lambda: AblationGains(beta=0.0), r"gain beta = 0.0"),
])
def test_gain_validation_messages(make, match):
    with pytest.raises(GainError, match=match):
        make()


@pytest.mark.parametrize(("make", "match"), [
    (lambda: ControllerOptions(switching="sat"), r"boundary_layer = 0.0 .*needed by 'sat'"),
    (lambda: ControllerOptions(switching="relay"), r"switching = 'relay' .* one of"),
    (lambda: ControllerOptions(fractional_method="fft"), r"fractional_method = 'fft'"),
])
def test_option_validation_messages(make, match):
    """Settings that are not gains raise OptionError, not GainError."""
    with pytest.raises(OptionError, match=match):
        make()


def test_step_size_check_matches_measured_regions():
    ctrl = AFoIFxTSM(NOMINAL, control_dt=1e-4, horizon=1.0)
    assert ctrl.step_size_check(1e-4) is None
    assert ctrl.step_size_check(2e-4) is None
    assert "ring" in ctrl.step_size_check(5e-4)
    assert "diverge" in ctrl.step_size_check(1e-3)
    soft = AFoIFxTSM(NOMINAL, SurfaceGains(sigma3=0.5), control_dt=1e-4, horizon=1.0)
    assert soft.step_size_check(1e-3) is None
