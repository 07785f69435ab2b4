"""The C99 controller runtime that `fosmc export c` ships (fosmc_controller.c; no Python here)."""
