"""Compiled pieces of the classic baselines (imports numba; the law modules reach them as
``C.<name>``)."""

from __future__ import annotations

import math
from collections import namedtuple

from .._jit import kernel
from .blocks import param, state, state2
from .classic import Params, State


# gains, h (control period), limits (n,), v (n,), saturated (n,), tangent (3, n), work (3, n), counter
ClassicBlocks = namedtuple("ClassicBlocks", ("gains", "h", "limits", "v", "saturated", "tangent", "work", "counter"))


@kernel(inline=True)
def classic_blocks(P, L, S):
    """The classic laws' blocks as ClassicBlocks (above)."""
    return ClassicBlocks(param(P, L, Params.GAINS), param(P, L, Params.STEP)[0], param(P, L, Params.LIMITS),
                         state(S, L, State.V), state(S, L, State.SATURATED), state2(S, L, State.TANGENT),
                         state2(S, L, State.WORK), state(S, L, State.COUNTER))


@kernel(inline=True)
def adapted_gain(S, L):
    """The (n,) adapted gain of the adaptive laws."""
    return state(S, L, State.GAIN)


@kernel(inline=True)
def clip_to_box(tau, limits, saturated):
    """tau clipped to |tau_i| <= limits_i in place; saturated_i = 1 where it was clipped."""
    for i in range(tau.shape[0]):
        clipped = min(max(tau[i], -limits[i]), limits[i])
        saturated[i] = 1.0 if clipped != tau[i] else 0.0
        tau[i] = clipped


@kernel(inline=True)
def adapt(gain, rate, floor, saturated, xi_out):
    """gain_i += rate_i (the law's increment for this step), kept >= floor; an increase on a
    saturated joint is dropped (the box, not a small gain, limits that joint: growing the gain
    there is windup). Logs the gains of joints 1-3 as xi."""
    n = gain.shape[0]
    for i in range(n):
        if rate[i] > 0.0 and saturated[i] != 0.0:
            continue
        gain[i] = max(floor, gain[i] + rate[i])
    for j in range(min(n, 3)):
        xi_out[j] = gain[j]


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


@kernel(inline=True)
def adaptive_twisting_torque(M0, b0, a, tau, e2_out, xi_out, limits, saturated, v, alpha, zeta, rate, h_beta_per_alpha,
                             alpha_min):
    """The adaptive super-twisting's torque tau = M0 a + b0 clipped to the box; on the joints the
    box did not clip, v advanced by -h beta_k zeta (beta_k = 2 eps alpha_k) and then alpha adapted."""
    inverse_dynamics(M0, b0, a, tau, e2_out, xi_out)
    clip_to_box(tau, limits, saturated)
    for i in range(tau.shape[0]):
        if saturated[i] == 0.0:
            v[i] -= h_beta_per_alpha * alpha[i] * zeta[i]
    adapt(alpha, rate, alpha_min, saturated, xi_out)
