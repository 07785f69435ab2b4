"""Controllers: FoIFxTSM, AFoIFxTSM (the paper), AFTFOSMC (R-B) and the ablation R-A."""

from .aftfosmc import AFTFOSMC
from .base import ControllerOptions, ControllerState, StepOutput
from .gains import AblationGains, Adaptation, AFTFOSMCGains, KnownBounds, SurfaceGains
from .integral_surface import AblationController, AFoIFxTSM, FoIFxTSM, t1_bound

CONTROLLERS = {
    "afoifxtsm": AFoIFxTSM,
    "foifxtsm": FoIFxTSM,
    "aftfosmc": AFTFOSMC,
    "ablation": AblationController,
}

__all__ = [
    "AFoIFxTSM", "FoIFxTSM", "AFTFOSMC", "AblationController", "CONTROLLERS",
    "ControllerOptions", "ControllerState", "StepOutput",
    "SurfaceGains", "AblationGains", "AFTFOSMCGains", "Adaptation", "KnownBounds", "t1_bound",
]
