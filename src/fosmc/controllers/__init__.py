"""Control laws: FoIFxTSM, AFoIFxTSM (the paper), AFTFOSMC (R-B) and the ablation R-A.

Each law is one module (gains, config mapping, kernel); [`fosmc.controllers.registry`][fosmc.controllers.registry]
maps ``controller.kind`` to it; [`fosmc.controllers.law`][fosmc.controllers.law] says what a law provides.
"""

from .aftfosmc import AFTFOSMC, AFTFOSMCGains
from .gains import Adaptation
from .integral_surface import (
    AblationController, AblationGains, AFoIFxTSM, FoIFxTSM, KnownBounds, SurfaceGains, t1_bound,
)
from .law import Controller, ControllerState, StepOutput
from .options import ControllerOptions

__all__ = [
    "AFoIFxTSM", "FoIFxTSM", "AFTFOSMC", "AblationController", "Controller",
    "ControllerOptions", "ControllerState", "StepOutput",
    "SurfaceGains", "AblationGains", "AFTFOSMCGains", "Adaptation", "KnownBounds", "t1_bound",
]
