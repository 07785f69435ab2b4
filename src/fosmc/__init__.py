"""fosmc: fractional-order fixed-time sliding-mode control of Euler-Lagrange systems.

A run flows through four steps, each importable from here::

    cfg = fosmc.load_config("paper", {"controller.beta": 0.9})   # fosmc.config: TOML -> Config
    sc = fosmc.build_scenario(cfg)                                # fosmc.build: Config -> Scenario
    result = fosmc.simulate(sc)                                   # fosmc.simulate: Scenario -> Result
    result = fosmc.run(cfg)                                       # the two last steps in one call

and many runs through [`run_many`][fosmc.many.run_many]. Names are loaded on first use, so ``import fosmc``
costs nothing.

Conventions used throughout:

* arrays are time-major: a signal is ``(T,)``, a joint series ``(T, n)``;
* SI units, angles in radians;
* the paper's symbols are spelled in ASCII: ``sigma1``, ``alpha1``, ``mu11``, ``beta``,
  ``gamma1``, ``eta1`` (the paper's eta-bar), ``xi`` (bounds) and ``xi0`` (initial estimates);
* ``x^[a] = |x|^a sign(x)`` element-wise ([`fosmc.signed_power.sig`][fosmc.signed_power.sig]), ``sign(0) = 0``;
* fractional operators are Riemann-Liouville with zero history before t = 0.
"""

from __future__ import annotations

import importlib

from .errors import (
    ConfigError, ConfigWarning, DivergenceError, FosmcError, GainError, OptionError, ShapeError, StepSizeWarning,
)

__version__ = "0.1.0"

_LAZY = {
    "Config": "fosmc.config", "load_config": "fosmc.config",
    "Scenario": "fosmc.scenario", "RunSpec": "fosmc.scenario",
    "build_scenario": "fosmc.build", "run": "fosmc.build",
    "simulate": "fosmc.simulate",
    "Result": "fosmc.result", "RunInfo": "fosmc.result",
    "run_many": "fosmc.many", "Job": "fosmc.many", "RunRecord": "fosmc.many",
    "RealTimeController": "fosmc.realtime",
    "register": "fosmc.controllers.registry",
}

__all__ = [
    "__version__", *_LAZY,
    "FosmcError", "ConfigError", "GainError", "OptionError", "ShapeError", "DivergenceError",
    "StepSizeWarning", "ConfigWarning",
]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'fosmc' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
