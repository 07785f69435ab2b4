"""FoIFxTSM (eqs. 12-14), AFoIFxTSM (eqs. 25-27) and the ablation R-A: one surface, one kernel.

Surface (9):  s = e2 + sigma1 int e2^[alpha1] + sigma2 int e2^[alpha2] + sigma3 I^{1-beta} e2,
              e2 = e1' + mu1 e1^[mu11] + mu2 e1^[mu22],  e1 = q - q_d.
tau1 (13):    -M0 [N + sigma1 e2^[alpha1] + sigma2 e2^[alpha2] + sigma3 D^beta e2
                   + mu1 mu11 |e1|^(mu11-1) e1' + mu2 mu22 |e1|^(mu22-1) e1']
tau2 (14) / tau3 (26): -M0 [(xi1 + xi2 ||q|| + xi3 ||q'||^2) sign(s) + sigma4 s^[gamma1] + sigma5 s^[gamma2]]
(27):         xi_hat' = eta * (||s||, ||s|| ||q||, ||s|| ||q'||^2)

FoIFxTSM uses known bounds xi (8); AFoIFxTSM estimates them by (27). The ablation R-A removes
the integral and super-linear terms (sigma1 = sigma2 = mu2 = 0, gamma2 = 1): a reconstruction of
an AFTFOSMC-like baseline from the proposed surface.

Discretisation (the paper leaves it open): the integrals of e2^[alpha] by the trapezoid rule,
I^{1-beta} and D^beta by the chosen streaming operator at the control period, xi_hat by
explicit Euler after use, the torque held over the period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._lazy import lazy_module
from .fractional_smc import FractionalSMC
from .implicit import GOVERNOR_RANGE, Discretization
from .gains import Adaptation, check_range
from .options import ControllerOptions
from ..slots import field_slots, pack_as, pack_fields

K = lazy_module("fosmc.controllers.blocks")
KI = lazy_module("fosmc.controllers.implicit_blocks")


@dataclass(frozen=True)
class SurfaceGains:
    """Gains of the fractional integral surface (9) and the reaching law (13)-(14)/(26); Table 1 defaults."""

    sigma1: float = 5.0
    sigma2: float = 25.0
    sigma3: float = 1.0
    alpha1: float = 0.9
    alpha2: float = 1.1
    beta: float = 0.99
    mu1: float = 10.0
    mu2: float = 10.0
    mu11: float = 0.9
    mu22: float = 1.01
    sigma4: float = 10.0
    sigma5: float = 100.0
    gamma1: float = 0.5
    gamma2: float = 1.1

    def __post_init__(self) -> None:
        for name in ("sigma1", "sigma2", "sigma3", "sigma4", "sigma5", "mu1", "mu2"):
            check_range(name, getattr(self, name), 0.0)
        check_range("alpha1", self.alpha1, 0.0, 1.0)
        check_range("alpha2", self.alpha2, 1.0)
        check_range("beta", self.beta, 0.0, 1.0)
        check_range("mu11", self.mu11, 0.0, 1.0)
        check_range("mu22", self.mu22, 1.0)
        check_range("gamma1", self.gamma1, 0.0, 1.0)
        check_range("gamma2", self.gamma2, 1.0)

    def packed(self) -> np.ndarray:
        """The gains in field order (SurfaceSlot): what the integral-surface kernels read."""
        return pack_fields(self)


SurfaceSlot = field_slots(SurfaceGains)  # the kernels read g[SurfaceSlot.SIGMA1], ...

# fosmc tune: key -> (low, high, log), inside the open ranges SurfaceGains checks
SURFACE_SPACE: dict[str, tuple[float, float, bool]] = {
    "sigma1": (0.5, 50.0, True), "sigma2": (2.5, 250.0, True), "sigma3": (0.05, 1.0, True),
    "sigma4": (1.0, 100.0, True), "sigma5": (10.0, 1000.0, True), "mu1": (1.0, 100.0, True),
    "mu2": (1.0, 100.0, True), "alpha1": (0.5, 0.99, False), "alpha2": (1.01, 1.5, False),
    "beta": (0.5, 0.999, False), "mu11": (0.5, 0.99, False), "mu22": (1.01, 1.5, False),
    "gamma1": (0.1, 0.95, False), "gamma2": (1.01, 1.5, False),
    "governor_acceleration": GOVERNOR_RANGE,
}
SURFACE_TUNED = ("sigma3", "sigma4", "sigma5", "mu1", "mu2")


@dataclass(frozen=True)
class AblationGains:
    """R-A: the surface without integral and super-linear terms (sigma1 = sigma2 = mu2 = 0, gamma2 = 1)."""

    sigma3: float = 1.0
    beta: float = 0.99
    mu1: float = 10.0
    mu11: float = 0.9
    sigma4: float = 10.0
    sigma5: float = 100.0
    gamma1: float = 0.5

    def __post_init__(self) -> None:
        for name in ("sigma3", "sigma4", "mu1"):
            check_range(name, getattr(self, name), 0.0)
        check_range("sigma5", self.sigma5, 0.0, low_closed=True)
        check_range("beta", self.beta, 0.0, 1.0)
        check_range("mu11", self.mu11, 0.0, 1.0)
        check_range("gamma1", self.gamma1, 0.0, 1.0)

    def packed(self) -> np.ndarray:
        """In the SurfaceGains layout, with the removed terms set to zero (alpha1, alpha2, mu22:
        any value their zero weight leaves unused)."""
        return pack_as(SurfaceGains, sigma1=0.0, sigma2=0.0, sigma3=self.sigma3, alpha1=0.5, alpha2=2.0,
                       beta=self.beta, mu1=self.mu1, mu2=0.0, mu11=self.mu11, mu22=2.0, sigma4=self.sigma4,
                       sigma5=self.sigma5, gamma1=self.gamma1, gamma2=1.0)


@dataclass(frozen=True)
class KnownBounds:
    """Bound (8) on the lumped uncertainty, ||U|| <= xi1 + xi2 ||q|| + xi3 ||dq||^2, for FoIFxTSM
    (config key ``controller.xi = [xi1, xi2, xi3]``).

    Not printed in the paper; the defaults are an assumption sized for the Section 5 scenario.
    """

    xi1: float = 1.0
    xi2: float = 0.1
    xi3: float = 0.1

    def __post_init__(self) -> None:
        for name in ("xi1", "xi2", "xi3"):
            check_range(name, getattr(self, name), 0.0, low_closed=True)

    def values(self) -> np.ndarray:
        return np.array([self.xi1, self.xi2, self.xi3])


def t1_bound(sigma4: float, sigma5: float, gamma1: float, gamma2: float, n: int) -> float:
    """Eq. (23): 2^((1-g1)/2)/(sigma4 (1-g1)) + 2^((1-g2)/2) n^((g2-1)/2)/(sigma5 (g2-1))."""
    return 2 ** ((1 - gamma1) / 2) / (sigma4 * (1 - gamma1)) + 2 ** ((1 - gamma2) / 2) * n ** (
        (gamma2 - 1) / 2
    ) / (sigma5 * (gamma2 - 1))


def sliding_bounds(g: SurfaceGains = SurfaceGains(), n: int = 2) -> dict[str, float]:
    """T1 (eq. 23) and scalar Lemma-1 bounds of the two sliding phases, T2 (e2 -> 0 reaching
    e1 = 0 through mu1, mu2) and T3 (s -> 0 through sigma1, sigma2), and their sum Ts1 (defaults:
    Table 1, two joints)."""
    t1 = t1_bound(g.sigma4, g.sigma5, g.gamma1, g.gamma2, n)
    t2 = 1 / (g.mu1 * (1 - g.mu11)) + 1 / (g.mu2 * (g.mu22 - 1))
    t3 = 1 / (g.sigma1 * (1 - g.alpha1)) + 1 / (g.sigma2 * (g.alpha2 - 1))
    return {"T1": t1, "T2": t2, "T3": t3, "Ts1": t1 + t2 + t3}


def feedthrough_ratio(sigma3: float, beta: float, sigma5: float, gamma2: float, control_dt: float
                      ) -> tuple[float, float]:
    """(a, r) with h = control_dt: a = sigma3 h^(1-beta)/Gamma(2-beta) is the share of the last
    step's change of e2 that sigma3 D^beta e2 feeds back at once; r = h sigma5 gamma2 / (1 - a) compares the
    per-step gain of the super-linear reaching term with the damping 1 - a that is left
    (infinite when a >= 1).
    """
    a = sigma3 * control_dt ** (1 - beta) / math.gamma(2 - beta)
    r = math.inf if a >= 1 else control_dt * sigma5 * gamma2 / (1 - a)
    return a, r


# r above which the paper scenario was measured to ring (5e-4 s) and to diverge (1e-3 s)
RINGING_RATIO = 0.5
DIVERGENCE_RATIO = 1.0


def integral_surface_step(P, L, S, X):
    """One control step of (9), (13) and (14)/(26); gains in the SurfaceGains layout (SurfaceSlot)."""
    n = L[0]
    io = K.io(X, n)
    q, dq, qd, dqd, ddqd, M0, b0, tau, s_out = io.q, io.dq, io.qd, io.dqd, io.ddqd, io.M0, io.b0, io.tau, io.s
    e2_out, xi_out = io.e2, io.xi
    fb = K.fractional_smc_blocks(P, L, S)
    g, eta, h, sw_width, fp, adaptive = fb.gains, fb.eta, fb.h, fb.boundary_layer, fb.operator, fb.adaptive
    sw_code, caputo, code, fstate, fstate_c, z = fb.switching, fb.caputo, fb.method, fb.frac, fb.frac_caputo, fb.z
    g_prev, xi, x0, counter, work = fb.g_prev, fb.xi, fb.x0, fb.counter, fb.work
    G = SurfaceSlot
    sigma1, sigma2, sigma3 = g[G.SIGMA1], g[G.SIGMA2], g[G.SIGMA3]
    alpha1, alpha2 = g[G.ALPHA1], g[G.ALPHA2]
    mu1, mu2, mu11, mu22 = g[G.MU1], g[G.MU2], g[G.MU11], g[G.MU22]
    sigma4, sigma5, gamma1, gamma2 = g[G.SIGMA4], g[G.SIGMA5], g[G.GAMMA1], g[G.GAMMA2]
    e1, de1, e2 = work[K.E1], work[K.DE1], work[K.E2]
    dterm = work[K.SHIFT2]
    K.surface_errors(q, dq, qd, dqd, mu1, mu2, mu11, mu22, e1, de1, e2, dterm)
    K.fractional_pair(code, fp, fstate, fstate_c, caputo, x0, counter, work, K.E2)
    frac_i, frac_d, w = work[K.FI], work[K.FD], work[K.W]
    rho, nq, ndq2 = K.robust_gain(xi, q, dq)
    for i in range(n):
        g1, g2 = K.sig_pair(e2[i], alpha1, alpha2)
        if counter[0] > 0.0:
            z[0, i] += 0.5 * h * (g_prev[0, i] + g1)
            z[1, i] += 0.5 * h * (g_prev[1, i] + g2)
        g_prev[0, i] = g1
        g_prev[1, i] = g2
        si = e2[i] + sigma1 * z[0, i] + sigma2 * z[1, i] + sigma3 * frac_i[i]
        s_out[i] = si
        e2_out[i] = e2[i]
        r1, r2 = K.sig_pair(si, gamma1, gamma2)
        w[i] = (
            sigma1 * g1 + sigma2 * g2 + sigma3 * frac_d[i] + dterm[i] - ddqd[i]
            + rho * K.switch(si, sw_code, sw_width) + sigma4 * r1 + sigma5 * r2
        )
    K.finish(M0, b0, w, tau, adaptive, eta, h, xi, xi_out, s_out, nq, ndq2, counter)


def implicit_surface_step(P, L, S, X):
    """One sample of the semi-implicit integral-surface law (fosmc.controllers.implicit); gains
    in the SurfaceGains layout (SurfaceSlot)."""
    n = L[0]
    io = K.io(X, n)
    q, dq, qd, dqd, ddqd, M0, b0, tau, s_out = io.q, io.dq, io.qd, io.dqd, io.ddqd, io.M0, io.b0, io.tau, io.s
    e2_out, xi_out = io.e2, io.xi
    fb = K.fractional_smc_blocks(P, L, S)
    g, eta, h, fp, adaptive, code, fstate = fb.gains, fb.eta, fb.h, fb.operator, fb.adaptive, fb.method, fb.frac
    z, g_prev, xi, counter, work = fb.z, fb.g_prev, fb.xi, fb.counter, fb.work
    ib = KI.implicit_blocks(P, L, S)
    ip, limits, gov, saturated, tau_prev = ib.params, ib.limits, ib.governor, ib.saturated, ib.tau_prev
    probe, iw = ib.probe, ib.work
    G = SurfaceSlot
    sigma1, sigma2, sigma3 = g[G.SIGMA1], g[G.SIGMA2], g[G.SIGMA3]
    alpha1, alpha2 = g[G.ALPHA1], g[G.ALPHA2]
    mu1, mu2, mu11, mu22 = g[G.MU1], g[G.MU2], g[G.MU11], g[G.MU22]
    sigma4, sigma5, gamma1, gamma2 = g[G.SIGMA4], g[G.SIGMA5], g[G.GAMMA1], g[G.GAMMA2]
    anti_windup = ip[KI.ANTI_WINDUP] != 0.0
    k = counter[0]
    qr, dqr, ddqr = iw[KI.QR], iw[KI.DQR], iw[KI.DDQR]
    KI.governed_reference(ip[KI.GOV_A], ip[KI.GOV_V], h, k == 0.0, gov, q, dq, qd, dqd, ddqd, qr, dqr, ddqr)
    e1, de1, e2, dterm = work[K.E1], work[K.DE1], work[K.E2], work[K.SHIFT2]
    K.surface_errors(q, dq, qr, dqr, mu1, mu2, mu11, mu22, e1, de1, e2, dterm)
    K.frac_step(code, fp, fstate, e2, work[K.FI], work[K.FD])
    ihat = iw[KI.IHAT]
    KI.next_integral(code, fp, fstate, probe, e2, ihat, work[K.TMP])
    s3, s3n = KI.sigma_ramp(sigma3, ip[KI.RAMP], k, h)
    frac_i, acc = work[K.FI], work[K.W]
    rho, nq, ndq2 = K.robust_gain(xi, q, dq)
    hk = h * rho
    tangent = iw[KI.TANGENT : KI.TANGENT + 3]
    b = 1.0 + s3n * ip[KI.C_I]
    short = False  # some |s_i| > h K: the gain cannot hold s at 0 this step
    for i in range(n):
        g1, g2 = K.sig_pair(e2[i], alpha1, alpha2)
        if k > 0.0 and not (anti_windup and saturated[i] != 0.0):
            z[0, i] += 0.5 * h * (g_prev[0, i] + g1)
            z[1, i] += 0.5 * h * (g_prev[1, i] + g2)
        g_prev[0, i] = g1
        g_prev[1, i] = g2
        si = e2[i] + sigma1 * z[0, i] + sigma2 * z[1, i] + s3 * frac_i[i]
        s_out[i] = si
        e2_out[i] = e2[i]
        s_next, _zeta = KI.reaching(si, hk, h * sigma4, h * sigma5, gamma1, gamma2, tangent, i)
        if abs(si) > hk:
            short = True
        delta = -((si - s_next) + h * (sigma1 * g1 + sigma2 * g2) + s3n * ihat[i] - s3 * frac_i[i]) / b
        acc[i] = delta / h + ddqr[i] - dterm[i]
    boxed = KI.apply_box(M0, b0, acc, tau, ip, limits, tau_prev, iw, saturated, h)
    KI.adapt(ip, boxed, adaptive, eta, h, xi, xi_out, s_out, nq, ndq2, short)
    counter[0] += 1.0


class _IntegralSurface(FractionalSMC):
    kernel = staticmethod(integral_surface_step)
    implicit_kernel = staticmethod(implicit_surface_step)
    reads_actuator = True

    def __init__(self, nominal, gains, options: ControllerOptions | None, *, control_dt: float, horizon: float,
                 discretization: Discretization | None = None, torque_limit=None, rate_limit: float | None = None):
        super().__init__(nominal, options, order=gains.beta, control_dt=control_dt, horizon=horizon, discretization=discretization,
                         torque_limit=torque_limit, rate_limit=rate_limit)
        self.gains = gains

    def _gains_vector(self) -> np.ndarray:
        return self.gains.packed()

    def t1_bound(self) -> float | None:
        g = self.gains
        return t1_bound(g.sigma4, g.sigma5, g.gamma1, g.gamma2, self.n)

    def step_size_check(self, control_dt: float) -> str | None:
        if self.implicit:
            return None  # the newest increment of the fractional term is solved for, not fed back
        g, G = self._gains_vector(), SurfaceSlot
        sigma3, beta, sigma5, gamma2 = g[G.SIGMA3], g[G.BETA], g[G.SIGMA5], g[G.GAMMA2]
        a, r = feedthrough_ratio(sigma3, beta, sigma5, gamma2, control_dt)
        if r < RINGING_RATIO:
            return None
        verdict = "diverge" if r >= DIVERGENCE_RATIO else "ring (torque spikes)"
        return (
            f"the control period (sim.control_dt, default sim.dt) = {control_dt:g} s is likely to make the sampled loop "
            f"{verdict}: sigma3 D^beta e2 feeds back "
            f"a = {a:.3f} of each step's change and dt*sigma5*gamma2/(1-a) = {r:.2f} (>= {RINGING_RATIO}); "
            "use a smaller step (the paper's gains converge at dt <= 2e-4 s)"
        )


class AFoIFxTSM(_IntegralSurface):
    """Adaptive fixed-time fractional-order integral sliding mode controller, eqs. (25)-(27)."""

    kind = "afoifxtsm"
    label = "AFoIFxTSM"
    source = "Ahmed, Azar, Tounsi & Ibraheem, *Fractal Fract.* 7(10), 712, 2023, eqs. (25)–(27)"
    search_space = SURFACE_SPACE
    tuned_by_default = SURFACE_TUNED
    compare_entries = {"AFoIFxTSM explicit": {"controller.discretization": "explicit"},
                       "AFoIFxTSM implicit": {"controller.discretization": "implicit"}}

    def __init__(self, nominal, gains: SurfaceGains = SurfaceGains(), adaptation: Adaptation = Adaptation(),
                 options: ControllerOptions | None = None, *, control_dt: float, horizon: float,
                 discretization: Discretization | None = None, torque_limit=None, rate_limit: float | None = None):
        super().__init__(nominal, gains, options, control_dt=control_dt, horizon=horizon, discretization=discretization,
                         torque_limit=torque_limit, rate_limit=rate_limit)
        self.adaptation = adaptation

    @classmethod
    def from_config(cls, keys):
        """controller.sigma1 ... gamma2 (SurfaceGains), eta1..eta3, xi0 (Adaptation), the options."""
        return {"gains": keys.build(SurfaceGains), "adaptation": keys.build(Adaptation),
                "options": keys.build(ControllerOptions), "discretization": keys.build(Discretization)}


class FoIFxTSM(_IntegralSurface):
    """Known-bound fixed-time fractional-order integral sliding mode controller, eqs. (12)-(14)."""

    kind = "foifxtsm"
    label = "FoIFxTSM"
    source = "the same paper, eqs. (12)–(14): AFoIFxTSM with known bounds xi instead of estimates"
    search_space = SURFACE_SPACE
    tuned_by_default = SURFACE_TUNED
    adaptive = False

    def __init__(self, nominal, gains: SurfaceGains = SurfaceGains(), bounds: KnownBounds = KnownBounds(),
                 options: ControllerOptions | None = None, *, control_dt: float, horizon: float,
                 discretization: Discretization | None = None, torque_limit=None, rate_limit: float | None = None):
        super().__init__(nominal, gains, options, control_dt=control_dt, horizon=horizon, discretization=discretization,
                         torque_limit=torque_limit, rate_limit=rate_limit)
        self.bounds = bounds

    @classmethod
    def from_config(cls, keys):
        """controller.sigma1 ... gamma2 (SurfaceGains), xi = [xi1, xi2, xi3] (KnownBounds), the options."""
        d = KnownBounds()
        xi = keys.get("xi", (d.xi1, d.xi2, d.xi3), tuple[float, float, float])
        bounds = keys.make(KnownBounds, dict(zip(("xi1", "xi2", "xi3"), xi)),
                           {"xi1": "xi[0]", "xi2": "xi[1]", "xi3": "xi[2]"})
        return {"gains": keys.build(SurfaceGains), "bounds": bounds, "options": keys.build(ControllerOptions),
                "discretization": keys.build(Discretization)}

    def _rates(self) -> np.ndarray:
        return np.zeros(3)

    def _initial_xi(self) -> np.ndarray:
        return self.bounds.values()


class AblationController(_IntegralSurface):
    """R-A: AFoIFxTSM without its integral and fixed-time terms (a reconstruction of the baseline)."""

    kind = "ablation"
    label = "AFoIFxTSM ablation (R-A)"
    source = "this project: the proposed surface without its integral and fixed-time terms"
    search_space = {k: SURFACE_SPACE[k] for k in ("sigma3", "beta", "mu1", "mu11", "sigma4", "sigma5", "gamma1")}
    tuned_by_default = ("sigma3", "sigma4", "sigma5", "mu1")

    def __init__(self, nominal, gains: AblationGains = AblationGains(), adaptation: Adaptation = Adaptation(),
                 options: ControllerOptions | None = None, *, control_dt: float, horizon: float,
                 discretization: Discretization | None = None, torque_limit=None, rate_limit: float | None = None):
        super().__init__(nominal, gains, options, control_dt=control_dt, horizon=horizon, discretization=discretization,
                         torque_limit=torque_limit, rate_limit=rate_limit)
        self.adaptation = adaptation

    @classmethod
    def from_config(cls, keys):
        """controller.sigma3, beta, mu1, mu11, sigma4, sigma5, gamma1 (AblationGains), eta1..eta3,
        xi0, the options."""
        return {"gains": keys.build(AblationGains), "adaptation": keys.build(Adaptation),
                "options": keys.build(ControllerOptions), "discretization": keys.build(Discretization)}

    def t1_bound(self) -> None:
        return None  # gamma2 = 1: no fixed-time reaching bound

    def step_size_check(self, control_dt: float) -> str | None:
        return None if self.gains.sigma5 == 0 else super().step_size_check(control_dt)




@dataclass(frozen=True)
class FixedTimeGains:
    """The surface (9) and reaching law of AFoIFxTSM without the fractional term sigma3 I^{1-beta} e2
    (the same keys as SurfaceGains, less sigma3 and beta)."""

    sigma1: float = 5.0
    sigma2: float = 25.0
    alpha1: float = 0.9
    alpha2: float = 1.1
    mu1: float = 10.0
    mu2: float = 10.0
    mu11: float = 0.9
    mu22: float = 1.01
    sigma4: float = 10.0
    sigma5: float = 100.0
    gamma1: float = 0.5
    gamma2: float = 1.1
    beta = 0.5  # the order of the (unused, zero-weighted) operator the shared kernel steps

    def __post_init__(self) -> None:
        SurfaceGains(**vars(self))  # the same ranges

    def packed(self) -> np.ndarray:
        """In the SurfaceGains layout, with sigma3 = 0."""
        return pack_as(SurfaceGains, **vars(self), sigma3=0.0, beta=self.beta)


class FxTSM(AFoIFxTSM):
    """The adaptive fixed-time integral sliding mode of AFoIFxTSM without its fractional term:
    the ablation that isolates what sigma3 I^{1-beta} e2 adds (R-A removes the integer-order
    fixed-time terms instead and keeps the fractional one)."""

    kind = "fxtsm"
    label = "FxTSM (no fractional term)"
    source = "this project (the ablation of σ3 I^{1−β} e2)"
    search_space = {k: v for k, v in SURFACE_SPACE.items() if k not in ("sigma3", "beta")}
    tuned_by_default = ("sigma4", "sigma5", "mu1", "mu2")
    compare_entries = {"FxTSM explicit": {"controller.discretization": "explicit"},
                       "FxTSM implicit": {"controller.discretization": "implicit"}}

    def __init__(self, nominal, gains: FixedTimeGains = FixedTimeGains(), adaptation: Adaptation = Adaptation(),
                 options: ControllerOptions | None = None, *, control_dt: float, horizon: float,
                 discretization: Discretization | None = None, torque_limit=None, rate_limit: float | None = None):
        super().__init__(nominal, gains, adaptation, options, control_dt=control_dt, horizon=horizon, discretization=discretization,
                         torque_limit=torque_limit, rate_limit=rate_limit)

    @classmethod
    def from_config(cls, keys):
        """controller.sigma1, sigma2, alpha1, alpha2, mu1, mu2, mu11, mu22, sigma4, sigma5, gamma1,
        gamma2 (FixedTimeGains), eta1..eta3, xi0, the options."""
        return {"gains": keys.build(FixedTimeGains), "adaptation": keys.build(Adaptation),
                "options": keys.build(ControllerOptions), "discretization": keys.build(Discretization)}
