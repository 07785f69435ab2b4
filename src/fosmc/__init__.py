"""fosmc: fractional-order fixed-time sliding-mode control of Euler-Lagrange systems.

Conventions used throughout:

* arrays are time-major: a signal is ``(T,)``, a joint series ``(T, n)``;
* SI units, angles in radians;
* the paper's symbols are spelled in ASCII: ``sigma1``, ``alpha1``, ``mu11``, ``beta``,
  ``gamma1``, ``eta1`` (the paper's eta-bar), ``xi`` (bounds), ``xi0`` (initial estimates);
* ``x^[a] = |x|^a sign(x)`` element-wise (:func:`fosmc.signed_power.sig`), ``sign(0) = 0``;
* fractional operators are Riemann-Liouville with zero history before t = 0.

Entry points: :func:`fosmc.simulate.simulate` (one loop), :func:`fosmc.runner.run` (a
config), :func:`fosmc.experiments.paper.reproduce` (Section 5).
"""

__version__ = "0.1.0"

from ._cache_guard import ensure_fresh_cache as _ensure_fresh_cache

_ensure_fresh_cache()
