"""Compiled pieces of the semi-implicit discretisation (imports numba; the law module reaches
them as ``KI.<name>``). The equations and their sources are in
[`fosmc.controllers.implicit`][fosmc.controllers.implicit].
All work in the law's own blocks: nothing is allocated.
"""

from __future__ import annotations

import math

from collections import namedtuple

from .._jit import kernel
from ..fractional.kernels import next_integral  # noqa: F401  (re-exported for the law kernel)
from .blocks import param, state, state2
from .fractional_smc import Params, State
from .implicit import IMPLICIT_PARAMS, MATRICES

# rows of the scratch block State.IWORK; then three n-row matrices (A, M0^-1, H) from MATRICES on
# (all scratch of one step but TANGENT, three rows kept from step to step by reaching)
QR, DQR, DDQR, IHAT, TAU_U, LO, HI, D, DNEW, ACTIVE, GRAD, RHS, TANGENT = range(13)

# offsets in Params.IMPLICIT, from its layout
_at = IMPLICIT_PARAMS.offset
C_I = _at("c_i", 0)
LEAK = _at("leakage", 0)
DEAD_ZONE = _at("dead_zone", 0)
XI_MAX = _at("xi_max", 0)
RAMP = _at("ramp", 0)
GOV_A = _at("governor_acceleration", 0)
GOV_V = _at("governor_velocity", 0)
PROJECTION = _at("projection", 0)
ANTI_WINDUP = _at("anti_windup", 0)
RATE = _at("rate_limit", 0)
ACCELERATION, CLIP = 0, 1  # box projections


# params (Params.IMPLICIT), limits (n,), governor (2, n), saturated (n,), tau_prev (n,), probe
# (operator-history scratch), work (State.IWORK)
ImplicitBlocks = namedtuple("ImplicitBlocks", ("params", "limits", "governor", "saturated", "tau_prev", "probe",
                                               "work"))


@kernel(inline=True)
def implicit_blocks(P, L, S):
    """The implicit discretisation's blocks as ImplicitBlocks (above)."""
    return ImplicitBlocks(param(P, L, Params.IMPLICIT), param(P, L, Params.LIMITS), state2(S, L, State.GOVERNOR),
                          state(S, L, State.SATURATED), state(S, L, State.TAU_PREV), state2(S, L, State.PROBE),
                          state2(S, L, State.IWORK))


@kernel(inline=True)
def _root_from_the_right(rho, hs4, hs5, g1, g2):
    """x > 0 with x + hs4 x^g1 + hs5 x^g2 = rho (> 0). With x = y^(1/g1) the left side is
    convex and increasing in y, so Newton from y = rho^g1 (right of the root) decreases to it
    monotonically, whatever the gains and the step."""
    p = 1.0 / g1
    e = g2 / g1
    y = rho**g1
    for _ in range(80):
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
    return y**p


@kernel(inline=True)
def _root_of_quadratic(r, a, c):
    """y >= 0 with c y^2 + a y = r (r > 0, c > 0), in the form without cancellation."""
    return 2.0 * r / (a + math.sqrt(a * a + 4.0 * c * r))


@kernel(inline=True)
def _root_half_power(rho, a, b, g2, tangent, i):
    """x > 0 with x + a sqrt(x) + b x^g2 = rho (> 0, g2 >= 1), to 1e-8 x with a bound, not an
    estimate, on the error. The part x + a sqrt(x) is solved exactly (a quadratic in sqrt(x))
    with B(x) = b x^g2 replaced by its Taylor polynomial at a point x_t (p = B(x_t), p1, p2 its
    derivatives), in three stages of cost:

    1. the tangent: (1 + p1) x + a sqrt(x) = rho - p + p1 x_t. B is convex, so the tangent lies
       below it and x lies right of the root, by at most f(x) (f' >= 1)
       = B''(xi) d^2 / 2 <= g2 (g2 - 1) p d^2 / (2 m^2), d = x - x_t, m = min(x, x_t) (for
       g2 > 2 only when x <= x_t: B'' grows there);
    2. (1 < g2 <= 3) the same with p2 d^2 / 2 moved to the right side, by one Newton step in
       sqrt(x) from stage 1 (which leaves the residual c dy^2, c = 1 + p1): |f(x2)| <=
       |B'''| |d2|^3 / 6 + p2 |d2^2 - d^2| / 2 + c dy^2, |B'''| <= g2 (g2 - 1) |g2 - 2| p / m2^3;
    3. otherwise x_t moves to the tangent's x (one power) and the stages repeat, converging
       quadratically from the right.

    x_t, x_t^(g2 - 1) and x_t^(g2 - 2) are kept per joint in ``tangent`` (x_t = 0: none yet),
    so while the root moves little between samples no power is evaluated at all (stage 1
    takes roots within about 0.5 % of x_t in the paper's run at h = 1e-4, stage 2 within
    about 2 % at 1e-3; about 1 % resp. 10 % of the calls evaluate a power there). A linear B (g2 = 1)
    is its own tangent: exact in one step."""
    tol = 1e-8
    linear = g2 == 1.0
    half_curvature = 0.5 * g2 * (g2 - 1.0)
    sixth_third = g2 * (g2 - 1.0) * abs(g2 - 2.0) / 6.0
    xt, vt, wt = tangent[0, i], tangent[1, i], tangent[2, i]
    x = 0.0
    for _ in range(60):
        if xt > 0.0:
            p, p1 = b * xt * vt, g2 * b * vt
        else:
            p, p1 = 0.0, (b if linear else 0.0)
        r = rho - p + p1 * xt
        c = 1.0 + p1
        y = _root_of_quadratic(r, a, c)
        x = y * y
        if not x > 0.0:  # the root underflows
            return 0.0
        if linear:
            break
        if xt > 0.0:
            d = x - xt
            m = min(x, xt)
            if (x <= xt or g2 <= 2.0) and half_curvature * p * d * d <= tol * x * m * m:
                break
            p2 = 2.0 * half_curvature * b * wt
            dy = -0.5 * p2 * d * d / (2.0 * c * y + a)  # one Newton step on the shifted quadratic
            y2 = y + dy
            if g2 <= 3.0 and y2 > 0.0:
                x2 = y2 * y2
                d2 = x2 - xt
                m2 = min(x2, xt)
                cube = m2 * m2 * m2
                bound = sixth_third * p * abs(d2 * d2 * d2) + (0.5 * p2 * abs(d2 * d2 - d * d) + c * dy * dy) * cube
                if bound <= tol * x2 * cube:
                    x = x2
                    break
        xt = x
        vt = math.exp((g2 - 1.0) * math.log(x))
        wt = vt / x
    tangent[0, i], tangent[1, i], tangent[2, i] = xt, vt, wt
    return x


@kernel(inline=True)
def reaching(r, hk, hs4, hs5, g1, g2, tangent, i):
    """(s*, zeta): the solution of s* = r - h [sigma4 s*^[g1] + sigma5 s*^[g2] + K zeta] with
    zeta in Sgn(s*) (hk = h K, hs4 = h sigma4, hs5 = h sigma5). |r| <= hK: s* = 0 and
    zeta = r / (hK), the projection onto [-1, 1]. Otherwise zeta = sign(r) and x = |s*| solves
    x + hs4 x^g1 + hs5 x^g2 = |r| - hK, strictly increasing in x.

    g1 = 1/2 (the paper's and R-B's value) with g2 >= 1: _root_half_power, exact for a linear
    term, otherwise from the Taylor polynomial of x^g2 at a point kept per joint (column i of
    ``tangent``, which the other path leaves alone), with a bound on the error. Any other g1:
    Halley's method on x from x = rho (f = x + hs4 x^g1 + hs5 x^g2 - rho, whose three
    derivatives come from the same two powers), stopped when the predicted error of the iterate,
    |f3 / (6 f1) - (f2 / (2 f1))^2| |dx|^3 (fj the j-th derivative), is below 1e-8 x. Either
    tolerance is below the scheme's own local error (backward Euler: O(h^2) of s's scale): an
    error of 1e-8 |s*| moves the commanded acceleration by 1e-8 |s*| / h (5e-7 rad/s^2 in the
    paper's run at h = 1e-4), far below any sensor's resolution. Where a Halley iterate leaves
    (0, rho] (near s = 0, where x^g1 is steep), the monotone Newton of _root_from_the_right
    takes over, to machine precision."""
    rho = abs(r) - hk
    if rho <= 0.0:
        return 0.0, (r / hk if hk > 0.0 else 0.0)
    sgn = 1.0 if r > 0.0 else -1.0
    if g1 == 0.5 and g2 >= 1.0:
        return sgn * _root_half_power(rho, hs4, hs5, g2, tangent, i), sgn
    c2a, c2b = g1 * (g1 - 1.0), g2 * (g2 - 1.0)
    c3a, c3b = c2a * (g1 - 2.0), c2b * (g2 - 2.0)
    x = rho
    linear = g2 == 1.0  # R-B's linear term: one power less
    for _ in range(8):
        lx = math.log(x)
        p1 = hs4 * math.exp(g1 * lx)
        p2 = hs5 * (x if linear else math.exp(g2 * lx))
        f = x + p1 + p2 - rho
        ix = 1.0 / x
        d1 = 1.0 + (g1 * p1 + g2 * p2) * ix
        id1 = 1.0 / d1
        a2 = 0.5 * (c2a * p1 + c2b * p2) * ix * ix * id1  # f2 / (2 f1)
        a3 = (c3a * p1 + c3b * p2) * ix * ix * ix * id1 * (1.0 / 6.0)  # f3 / (6 f1)
        dx = f * id1 / (1.0 - f * id1 * a2)
        x_new = x - dx
        if not 0.0 < x_new <= rho:
            break
        adx = abs(dx)
        if abs(a3 - a2 * a2) * adx * adx * adx <= 1e-8 * x_new:
            return sgn * x_new, sgn
        x = x_new
    return sgn * _root_from_the_right(rho, hs4, hs5, g1, g2), sgn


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


@kernel
def apply_box(M0, b0, acc, tau, ip, limits, tau_prev, w, saturated, h):
    """tau_u = b0 + M0 acc projected onto the box (torque limits, and the rate limit around the
    last torque: the actuator starts at rest, tau_{-1} = 0); True when the box changed it.
    Called, not inlined: the projection's active-set solve was a third of each implicit law's
    compile time, and as a kernel of its own it compiles once for all of them."""
    n = b0.shape[0]
    tau_u, lo, hi = w[TAU_U], w[LO], w[HI]
    rate = ip[RATE]
    for i in range(n):
        t = b0[i]
        for j in range(n):
            t += M0[i, j] * acc[j]
        tau_u[i] = t
        lo[i], hi[i] = -limits[i], limits[i]
        if rate < math.inf:
            lo[i] = max(lo[i], tau_prev[i] - rate * h)
            hi[i] = min(hi[i], tau_prev[i] + rate * h)
    boxed = project_box(M0, n, int(ip[PROJECTION]), w, tau, saturated)
    for i in range(n):
        tau_prev[i] = tau[i]
    return boxed


@kernel(inline=True)
def adapt(ip, boxed, adaptive, eta, h, xi, xi_out, s, nq, ndq2, short):
    """Log the estimates used, then advance them outside the dead zone (some |s_i| > hK and
    ||s|| > adapt_dead_zone): xi <- clip((xi + h eta phi ||s||) / (1 + h leakage), 0, xi_max);
    inside it, and while the box acts (``boxed``, with anti-windup), they are frozen."""
    n = s.shape[0]
    for j in range(3):
        xi_out[j] = xi[j]
    if adaptive and not (ip[ANTI_WINDUP] != 0.0 and boxed):
        ns = 0.0
        for i in range(n):
            ns += s[i] * s[i]
        ns = math.sqrt(ns)
        if short and ns > ip[DEAD_ZONE]:  # outside the dead zone: adapt, with leakage (backward Euler)
            leak = 1.0 + h * ip[LEAK]
            for j in range(3):
                phi = 1.0 if j == 0 else (nq if j == 1 else ndq2)
                xi[j] = min(max((xi[j] + h * eta[j] * phi * ns) / leak, 0.0), ip[XI_MAX + j])


@kernel(inline=True)
def sigma_ramp(sigma, ramp, k, h):
    """(sigma at sample k, at sample k + 1): a fractional term's weight, rising linearly over
    the first ``ramp`` seconds (ramp = 0: constant)."""
    if ramp > 0.0:
        return sigma * min(1.0, k * h / ramp), sigma * min(1.0, (k + 1.0) * h / ramp)
    return sigma, sigma
