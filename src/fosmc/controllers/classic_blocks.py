"""Compiled pieces of the classic baselines (imports numba; the law modules reach them as
``C.<name>``)."""

from __future__ import annotations

import math

from .._jit import kernel
from .blocks import param, state, state2
from .classic import Params, State


@kernel(inline=True)
def classic_blocks(P, L, S):
    """(gains, h, torque limits, v, saturated, tangent, work (2, n), counter)."""
    return (param(P, L, Params.GAINS), param(P, L, Params.STEP)[0], param(P, L, Params.LIMITS),
            state(S, L, State.V), state(S, L, State.SATURATED), state2(S, L, State.TANGENT),
            state2(S, L, State.WORK), state(S, L, State.COUNTER))


@kernel(inline=True)
def inverse_dynamics(M0, b0, a, tau, e2_out, xi_out):
    """tau = M0 a + b0 (the nominal model's inverse dynamics); e2 logged as NaN and xi as 0
    (the classic laws have neither)."""
    n = b0.shape[0]
    for i in range(n):
        e2_out[i] = math.nan
        t = b0[i]
        for j in range(n):
            t += M0[i, j] * a[j]
        tau[i] = t
    for j in range(3):
        xi_out[j] = 0.0


@kernel(inline=True)
def saturation(s, phi):
    """sat(s / phi) (phi > 0), sign(s) for phi = 0 (0 at s = 0)."""
    if phi > 0.0:
        return min(1.0, max(-1.0, s / phi))
    return 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
