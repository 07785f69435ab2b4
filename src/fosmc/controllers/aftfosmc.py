"""AFTFOSMC baseline, reconstruction R-B (SPEC 7.1; the source paper was not available).

s_b = e1' + lam I^{1-alpha}[e1^[gamma]]
tau = -M0 [N + lam D^alpha[e1^[gamma]] + (xi1 + xi2 ||q|| + xi3 ||q'||^2) sign(s_b) + k2 s_b^[rho] + k1 s_b]
with the adaptive law (27) on s_b. Finite-time (not fixed-time) reaching.
"""

from __future__ import annotations

import numpy as np

from .base import ControllerBase, ControllerOptions
from .gains import Adaptation, AFTFOSMCGains
from .kernels import AFTFOSMC_LAW


class AFTFOSMC(ControllerBase):
    kind = "aftfosmc"
    label = "AFTFOSMC (R-B)"
    law = AFTFOSMC_LAW

    def __init__(self, nominal, gains: AFTFOSMCGains = AFTFOSMCGains(), adaptation: Adaptation = Adaptation(),
                 options: ControllerOptions | None = None, *, dt: float, horizon: float):
        options = options or ControllerOptions()
        super().__init__(nominal, options, order=gains.alpha, dt=dt, horizon=horizon)
        self.gains = gains
        self.adaptation = adaptation
        self._g = gains.packed()
        self._eta = adaptation.rates()

    def _initial_xi(self) -> np.ndarray:
        return np.array(self.adaptation.xi0, dtype=float)
