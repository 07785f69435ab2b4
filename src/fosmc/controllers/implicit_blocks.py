"""Compiled pieces of the semi-implicit discretisation (imports numba; the law module reaches
them as ``KI.<name>``). The equations and their sources are in :mod:`fosmc.controllers.implicit`.
All work in the law's own blocks: nothing is allocated.
"""

from __future__ import annotations

import math

from .._jit import kernel
from ..fractional.kernels import next_integral  # noqa: F401  (re-exported for the law kernel)
from .blocks import param, state, state2
from .fractional_smc import Params, State
from .implicit import MATRICES

# rows of the scratch block State.IWORK; then three n-row matrices (A, M0^-1, H) from MATRICES on
QR, DQR, DDQR, IHAT, TAU_U, LO, HI, D, DNEW, ACTIVE, GRAD, RHS = range(MATRICES)

# Params.IMPLICIT
C_I, LEAK, DEAD_ZONE, XI_MAX, RAMP, GOV_A, GOV_V, PROJECTION, ANTI_WINDUP, RATE = 0, 1, 2, 3, 6, 7, 8, 9, 10, 11
IMPLICIT_SIZE = 12
ACCELERATION, CLIP = 0, 1  # box projections


@kernel(inline=True)
def implicit_blocks(P, L, S):
    """(implicit parameters, torque limits, governor state (2, n), saturated flags, previous
    torque, probe scratch, work)."""
    return (param(P, L, Params.IMPLICIT), param(P, L, Params.LIMITS), state2(S, L, State.GOVERNOR),
            state(S, L, State.SATURATED), state(S, L, State.TAU_PREV), state2(S, L, State.PROBE),
            state2(S, L, State.IWORK))


@kernel(inline=True)
def reaching(r, hk, hs4, hs5, g1, g2):
    """(s*, zeta): the solution of s* = r - h [sigma4 s*^[g1] + sigma5 s*^[g2] + K zeta] with
    zeta in Sgn(s*) (hk = h K, hs4 = h sigma4, hs5 = h sigma5). |r| <= hK: s* = 0 and
    zeta = r / (hK), the projection onto [-1, 1]. Otherwise zeta = sign(r) and x = |s*| solves
    x + hs4 x^g1 + hs5 x^g2 = |r| - hK, strictly increasing in x; with x = y^(1/g1) the left side
    is convex in y, so Newton from y = (|r| - hK)^g1 (right of the root) decreases to it
    monotonically."""
    rho = abs(r) - hk
    if rho <= 0.0:
        return 0.0, (r / hk if hk > 0.0 else 0.0)
    p = 1.0 / g1
    e = g2 / g1
    y = rho**g1
    for _ in range(60):
        x = y**p
        ye = y**e
        f = x + hs4 * y + hs5 * ye - rho
        dy = f / ((p * x + hs5 * e * ye) / y + hs4)
        y_new = y - dy
        if not y_new > 0.0:  # rounding at a root next to 0
            y_new = 0.5 * y
        done = abs(dy) <= 1e-15 * y
        y = y_new
        if done:
            break
    sgn = 1.0 if r > 0.0 else -1.0
    return sgn * y**p, sgn


@kernel(inline=True)
def _solve(A, b, x, n):
    """x <- A^-1 b by Gaussian elimination with partial pivoting (A and b are overwritten)."""
    for c in range(n):
        piv = c
        for r in range(c + 1, n):
            if abs(A[r, c]) > abs(A[piv, c]):
                piv = r
        if piv != c:
            for j in range(n):
                A[c, j], A[piv, j] = A[piv, j], A[c, j]
            b[c], b[piv] = b[piv], b[c]
        d = A[c, c]
        for r in range(c + 1, n):
            f = A[r, c] / d
            if f != 0.0:
                for j in range(c, n):
                    A[r, j] -= f * A[c, j]
                b[r] -= f * b[c]
    for c in range(n - 1, -1, -1):
        acc = b[c]
        for j in range(c + 1, n):
            acc -= A[c, j] * x[j]
        x[c] = acc / A[c, c]


@kernel(inline=True)
def _metric(M0, w, n):
    """H = M0^-2 into w[MATRICES + 2n:], the metric of ||M0^-1 (tau - tau_u)||^2 (the
    acceleration the box takes away); M0^-1 column by column into w[MATRICES + n:]."""
    A, Minv, H = MATRICES, MATRICES + n, MATRICES + 2 * n
    for col in range(n):
        for i in range(n):
            for j in range(n):
                w[A + i, j] = M0[i, j]
            w[RHS, i] = 1.0 if i == col else 0.0
        _solve(w[A : A + n], w[RHS], w[DNEW], n)
        for i in range(n):
            w[Minv + i, col] = w[DNEW, i]
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += w[Minv + i, k] * w[Minv + k, j]
            w[H + i, j] = acc


@kernel(inline=True)
def project_box(M0, n, how, w, tau, saturated):
    """tau <- the point of the box [w[LO], w[HI]] nearest to w[TAU_U]: per joint (CLIP), or in
    the acceleration metric ||M0^-1 (tau - tau_u)|| (ACCELERATION: a strictly convex QP with
    bounds, solved exactly by a primal active-set method, Nocedal & Wright, Numerical
    Optimization, 2006, sec. 16.5). saturated[i] <- 1 where tau_i is on a bound. Returns True
    when the box changed the command."""
    tu, lo, hi = w[TAU_U], w[LO], w[HI]
    inside = True
    for i in range(n):
        if not lo[i] <= tu[i] <= hi[i]:
            inside = False
    if inside:
        for i in range(n):
            tau[i] = tu[i]
            saturated[i] = 0.0
        return False
    d, dnew, active, g, rhs = w[D], w[DNEW], w[ACTIVE], w[GRAD], w[RHS]
    for i in range(n):  # start from per-joint clipping, a feasible point
        active[i] = 1.0 if tu[i] > hi[i] else (-1.0 if tu[i] < lo[i] else 0.0)
        d[i] = (hi[i] - tu[i]) if active[i] > 0 else ((lo[i] - tu[i]) if active[i] < 0 else 0.0)
    if how == ACCELERATION:
        _metric(M0, w, n)
        A, H = MATRICES, MATRICES + 2 * n
        for _ in range(4 * n + 8):
            for i in range(n):  # minimise over the free joints with the active ones held
                for j in range(n):
                    w[A + i, j] = (1.0 if i == j else 0.0) if active[i] != 0.0 else w[H + i, j]
                rhs[i] = d[i] if active[i] != 0.0 else 0.0
            _solve(w[A : A + n], rhs, dnew, n)
            t, block, side = 1.0, -1, 0.0
            for i in range(n):
                if active[i] == 0.0:
                    step = dnew[i] - d[i]
                    if d[i] + step < lo[i] - tu[i] and step < 0.0:
                        ti = (lo[i] - tu[i] - d[i]) / step
                        if ti < t:
                            t, block, side = ti, i, -1.0
                    elif d[i] + step > hi[i] - tu[i] and step > 0.0:
                        ti = (hi[i] - tu[i] - d[i]) / step
                        if ti < t:
                            t, block, side = ti, i, 1.0
            for i in range(n):
                if active[i] == 0.0:
                    d[i] += t * (dnew[i] - d[i])
            if block >= 0:
                active[block] = side
                d[block] = (hi[block] if side > 0 else lo[block]) - tu[block]
                continue
            worst, violation, gmax = -1, 0.0, 0.0
            for i in range(n):
                acc = 0.0
                for j in range(n):
                    acc += w[H + i, j] * d[j]
                g[i] = acc
                gmax = max(gmax, abs(acc))
            for i in range(n):  # a bound that pushes the wrong way is released
                v = g[i] * active[i]
                if v > violation:
                    worst, violation = i, v
            if worst < 0 or violation <= 1e-12 * gmax:
                break
            active[worst] = 0.0
    for i in range(n):
        if active[i] > 0:
            tau[i] = hi[i]
        elif active[i] < 0:
            tau[i] = lo[i]
        else:
            tau[i] = min(max(tu[i] + d[i], lo[i]), hi[i])
        saturated[i] = 1.0 if active[i] != 0.0 else 0.0
    return True


@kernel(inline=True)
def governed_reference(A, V, h, first, gov, q, dq, qd, dqd, ddqd, qr, dqr, ddqr):
    """The reference the law tracks. A = 0: q_d itself. Otherwise a governor: the offset
    (e, v) = (q_r - q_d, q_r' - q_d'), started at the measured error, is driven to 0 as a double
    integrator with |e''| <= A, at most V fast and on the braking curve |v| = sqrt(A |e|) (half
    the authority, so the curve can be followed), landing on 0 exactly. The law then meets
    only errors the torque box can remove (a reference governor; cf. the proxy of Kikuuwe et
    al., IEEE T-RO 26(4), 2010)."""
    n = q.shape[0]
    if not A > 0.0:
        for i in range(n):
            qr[i], dqr[i], ddqr[i] = qd[i], dqd[i], ddqd[i]
        return
    if first:
        for i in range(n):
            gov[0, i] = q[i] - qd[i]
            gov[1, i] = dq[i] - dqd[i]
    for i in range(n):
        e, v = gov[0, i], gov[1, i]
        a = abs(e)
        vt = min(V, math.sqrt(A * a), a / h)
        if e > 0.0:
            vt = -vt
        u = min(max((vt - v) / h, -A), A)
        qr[i], dqr[i], ddqr[i] = qd[i] + e, dqd[i] + v, ddqd[i] + u
        if a / h <= min(V, math.sqrt(A * a)) and abs(vt - v) <= A * h:  # this step lands on 0: at rest there
            gov[0, i] = 0.0
            gov[1, i] = 0.0
        else:
            v = v + h * u
            gov[0, i] = e + h * v
            gov[1, i] = v
