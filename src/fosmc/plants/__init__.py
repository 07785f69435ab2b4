"""Plants advance the true dynamics over one integration step with the torque held (zero-order hold)."""

from .rk4 import CompiledPlant, RK4Plant, make_plant

__all__ = ["RK4Plant", "CompiledPlant", "make_plant"]
