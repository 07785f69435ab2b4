"""FoIFxTSM (eqs. 12-14), AFoIFxTSM (eqs. 25-27) and the ablation R-A (SPEC 7.2).

Surface (9):  s = e2 + sigma1 int e2^[alpha1] + sigma2 int e2^[alpha2] + sigma3 I^{1-beta} e2,
              e2 = e1' + mu1 e1^[mu11] + mu2 e1^[mu22],  e1 = q - q_d.
tau1 (13):    -M0 [N + sigma1 e2^[alpha1] + sigma2 e2^[alpha2] + sigma3 D^beta e2
                   + mu1 mu11 |e1|^(mu11-1) e1' + mu2 mu22 |e1|^(mu22-1) e1']
tau2 (14) / tau3 (26): -M0 [(xi1 + xi2 ||q|| + xi3 ||q'||^2) sign(s) + sigma4 s^[gamma1] + sigma5 s^[gamma2]]
(27):         xi_hat' = eta * (||s||, ||s|| ||q||, ||s|| ||q'||^2)
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import gamma as gamma_fn

from .base import ControllerBase, ControllerOptions
from .gains import AblationGains, Adaptation, KnownBounds, SurfaceGains
from .kernels import INTEGRAL_SURFACE


def t1_bound(sigma4: float, sigma5: float, gamma1: float, gamma2: float, n: int) -> float:
    """Eq. (23): 2^((1-g1)/2)/(sigma4 (1-g1)) + 2^((1-g2)/2) n^((g2-1)/2)/(sigma5 (g2-1))."""
    return 2 ** ((1 - gamma1) / 2) / (sigma4 * (1 - gamma1)) + 2 ** ((1 - gamma2) / 2) * n ** (
        (gamma2 - 1) / 2
    ) / (sigma5 * (gamma2 - 1))


def feedthrough_ratio(sigma3: float, beta: float, sigma5: float, gamma2: float, dt: float) -> tuple[float, float]:
    """(a, r): a = sigma3 dt^(1-beta)/Gamma(2-beta) is the share of the last step's change of e2
    that sigma3 D^beta e2 feeds back at once; r = dt sigma5 gamma2 / (1 - a) compares the
    per-step gain of the super-linear reaching term with the damping 1 - a that is left.
    """
    a = sigma3 * dt ** (1 - beta) / gamma_fn(2 - beta)
    r = math.inf if a >= 1 else dt * sigma5 * gamma2 / (1 - a)
    return a, r


# r above which the paper scenario was measured to ring (5e-4 s) and to diverge (1e-3 s)
RINGING_RATIO = 0.5
DIVERGENCE_RATIO = 1.0


class _IntegralSurfaceController(ControllerBase):
    adaptive = True
    law = INTEGRAL_SURFACE

    def __init__(self, nominal, gains, xi_or_eta, options: ControllerOptions | None = None, *, dt: float, horizon: float):
        options = options or ControllerOptions()
        super().__init__(nominal, options, order=gains.beta, dt=dt, horizon=horizon)
        self.gains = gains
        self._g = gains.packed()
        self._set_robust(xi_or_eta)

    def _set_robust(self, obj) -> None:
        self.adaptation = obj
        self._eta = obj.rates()

    def _initial_xi(self) -> np.ndarray:
        return np.array(self.adaptation.xi0, dtype=float)

    def t1_bound(self) -> float | None:
        g = self.gains
        return t1_bound(g.sigma4, g.sigma5, g.gamma1, g.gamma2, self.n)

    def step_size_check(self, dt: float) -> str | None:
        g = self._g
        sigma3, beta, sigma5, gamma2 = g[2], g[5], g[11], g[13]
        a, r = feedthrough_ratio(sigma3, beta, sigma5, gamma2, dt)
        if r < RINGING_RATIO:
            return None
        verdict = "diverge" if r >= DIVERGENCE_RATIO else "ring (torque spikes)"
        return (
            f"sim.dt = {dt:g} s is likely to make the sampled loop {verdict}: sigma3 D^beta e2 feeds back "
            f"a = {a:.3f} of each step's change and dt*sigma5*gamma2/(1-a) = {r:.2f} (>= {RINGING_RATIO}); "
            "use a smaller step (the paper's gains converge at dt <= 2e-4 s)"
        )


class AFoIFxTSM(_IntegralSurfaceController):
    """Adaptive fixed-time fractional-order integral sliding mode controller, eqs. (25)-(27)."""

    kind = "afoifxtsm"
    label = "AFoIFxTSM"

    def __init__(self, nominal, gains: SurfaceGains = SurfaceGains(), adaptation: Adaptation = Adaptation(),
                 options: ControllerOptions | None = None, *, dt: float, horizon: float):
        super().__init__(nominal, gains, adaptation, options, dt=dt, horizon=horizon)


class FoIFxTSM(_IntegralSurfaceController):
    """Known-bound fixed-time fractional-order integral sliding mode controller, eqs. (12)-(14)."""

    kind = "foifxtsm"
    label = "FoIFxTSM"
    adaptive = False

    def __init__(self, nominal, gains: SurfaceGains = SurfaceGains(), bounds: KnownBounds = KnownBounds(),
                 options: ControllerOptions | None = None, *, dt: float, horizon: float):
        super().__init__(nominal, gains, bounds, options, dt=dt, horizon=horizon)

    def _set_robust(self, obj) -> None:
        self.bounds = obj
        self._eta = np.zeros(3)

    def _initial_xi(self) -> np.ndarray:
        return self.bounds.values()


class AblationController(_IntegralSurfaceController):
    """R-A: AFoIFxTSM without its integral and fixed-time terms (a reconstruction of the baseline)."""

    kind = "ablation"
    label = "AFoIFxTSM ablation (R-A)"

    def __init__(self, nominal, gains: AblationGains = AblationGains(), adaptation: Adaptation = Adaptation(),
                 options: ControllerOptions | None = None, *, dt: float, horizon: float):
        super().__init__(nominal, gains, adaptation, options, dt=dt, horizon=horizon)

    def t1_bound(self) -> None:
        return None  # gamma2 = 1: no fixed-time reaching bound

    def step_size_check(self, dt: float) -> str | None:
        return None if self.gains.sigma5 == 0 else super().step_size_check(dt)
