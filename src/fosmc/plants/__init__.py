"""Plants advance the true dynamics over one control step with the torque held (zero-order hold)."""

from .rk4 import CompiledModelPlant, CompiledTwoLinkPlant, RK4Plant, make_plant

__all__ = ["RK4Plant", "CompiledTwoLinkPlant", "CompiledModelPlant", "make_plant"]
