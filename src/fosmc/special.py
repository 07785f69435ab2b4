"""The Gamma function as scipy computes it, without importing scipy.

The fractional operators need Gamma at a few scalar points (1 - beta, 2 - beta, 3 - beta) when
they are designed; ``scipy.special`` costs 0.2 s to import, a quarter of a CLI run. ``gamma``
is the Cephes algorithm that ``scipy.special.gamma`` uses (shift into [2, 3) by the recurrence,
then a rational approximation), written with the same operations in the same order, so it
returns the same doubles: ``tests/test_special.py`` checks it against scipy bit for bit over a
million points. Outside (0, 33] it calls scipy.
"""

from __future__ import annotations

_P = (1.60119522476751861407E-4, 1.19135147006586384913E-3, 1.04213797561761569935E-2, 4.76367800457137231464E-2,
      2.07448227648435975150E-1, 4.94214826801497100753E-1, 9.99999999999999996796E-1)
_Q = (-2.31581873324120129819E-5, 5.39605580493303397842E-4, -4.45641913851797240494E-3, 1.18139785222060435552E-2,
      3.58236398605498653373E-2, -2.34591795718243348568E-1, 7.14304917030273074085E-2, 1.00000000000000000320E0)
_EULER = 0.5772156649015329


def _polevl(x: float, coef: tuple[float, ...]) -> float:
    ans = coef[0]
    for c in coef[1:]:
        ans = ans * x + c
    return ans


def gamma(x: float) -> float:
    """Gamma(x) (scipy.special.gamma's value)."""
    x = float(x)
    if not 0.0 < x <= 33.0:
        from scipy.special import gamma as scipy_gamma

        return float(scipy_gamma(x))
    z = 1.0
    while x >= 3.0:
        x -= 1.0
        z *= x
    while x < 2.0:
        if x < 1e-9:
            return z / ((1.0 + _EULER * x) * x)
        z /= x
        x += 1.0
    if x == 2.0:
        return z
    x -= 2.0
    return z * _polevl(x, _P) / _polevl(x, _Q)
