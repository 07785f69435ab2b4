"""Settings of the fractional sliding-mode laws that are not gains of the paper."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import OptionError
from ..fractional.methods import METHODS

SWITCHING = ("sign", "sat", "tanh")  # codes 0, 1, 2 of fosmc.signed_power.switch


@dataclass(frozen=True)
class ControllerOptions:
    """Implementation choices that are not gains of the paper.

    switching: ``sign`` (the paper), ``sat`` or ``tanh`` with ``boundary_layer`` width.
    fractional_method: see [`fosmc.fractional.operator`][fosmc.fractional.operator]. caputo: use the Caputo derivative
    in the control law (breaks D = dI/dt when the first sample is nonzero; the paper uses RL).
    soe_tolerance: relative error of the sum-of-exponentials kernels. fractional_memory: the
    window (s) of ``fractional_method = "gl-window"`` (required by it, refused by the others).
    """

    switching: str = "sign"
    boundary_layer: float = 0.0
    fractional_method: str = "soe"
    caputo: bool = False
    soe_tolerance: float = 1e-8
    fractional_memory: float | None = None

    def __post_init__(self) -> None:
        if self.switching not in SWITCHING:
            raise OptionError("switching", self.switching, f"one of {sorted(SWITCHING)}")
        if self.switching != "sign" and not self.boundary_layer > 0:
            raise OptionError("boundary_layer", self.boundary_layer, f"0 < boundary_layer (needed by '{self.switching}')")
        if not self.boundary_layer >= 0:
            raise OptionError("boundary_layer", self.boundary_layer, "0 <= boundary_layer")
        if self.fractional_method not in METHODS:
            raise OptionError("fractional_method", self.fractional_method, f"one of {sorted(METHODS)}")
        if not 0 < self.soe_tolerance < 1e-2:
            raise OptionError("soe_tolerance", self.soe_tolerance, "0 < soe_tolerance < 0.01")
        from ..fractional.methods import check_window

        check_window(self.fractional_method, self.fractional_memory)

    @property
    def switching_code(self) -> int:
        return SWITCHING.index(self.switching)
