"""Riemann-Liouville fractional operators, streaming and offline.

Conventions: lower terminal 0, zero history before t = 0 (RL, not Caputo: the paper's step
(9) -> (10) needs D^beta = d/dt I^{1-beta}); time-major arrays; the step-0 value of the
derivative is ``h^-beta f_0`` (see [`fosmc.fractional.operator`][fosmc.fractional.operator] for each method).

>>> import numpy as np, fosmc.fractional as fr
>>> t = np.arange(0, 1.0001, 1e-3)
>>> d = fr.derivative(np.ones_like(t), 0.5, 1e-3)   # ~ t^-0.5 / Gamma(0.5)
"""

from .methods import METHODS

__all__ = ["FractionalOperator", "METHODS", "design", "integral", "derivative"]

# design/FractionalOperator need scipy.special and the offline functions scipy.signal (about
# 1 s to import together): loaded on first use, so that configs and the CLI start fast
_LAZY = {"FractionalOperator": "operator", "design": "operator", "integral": "offline", "derivative": "offline"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
