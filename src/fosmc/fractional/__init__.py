"""Riemann-Liouville fractional operators, streaming and offline.

Conventions: lower terminal 0, zero history before t = 0 (RL, not Caputo: the paper's step
(9) -> (10) needs D^beta = d/dt I^{1-beta}); time-major arrays; the step-0 value of the
derivative is ``h^-beta f_0`` (see :mod:`fosmc.fractional.operator` for each method).

>>> import numpy as np, fosmc.fractional as fr
>>> t = np.arange(0, 1.0001, 1e-3)
>>> d = fr.derivative(np.ones_like(t), 0.5, 1e-3)   # ~ t^-0.5 / Gamma(0.5)
"""

from .offline import derivative, integral
from .operator import METHODS, FractionalOperator, design

__all__ = ["FractionalOperator", "METHODS", "design", "integral", "derivative"]
