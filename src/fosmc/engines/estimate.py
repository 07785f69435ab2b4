"""The estimator's kernels (what each kind computes: [`fosmc.estimator`][fosmc.estimator]).

``estimate(kg, n, X, lp, ls)`` runs at sample kg after the sensor has written its output into X.q
and X.dq, and replaces them with the estimate the law reads. ``record_acceleration(kg, tau, X,
lp, ls)`` runs after the actuator: the nominal model's acceleration M0^-1 (tau - b0) from the
applied torque (M0 and b0 as the law read them, at the estimate) goes into the delay line's
entry kg, where the prediction of sample kg + 1 + d and the delay's forward prediction find it.

The estimate is the filter's at the measurement's time kg - d; the filter steps when that time
advances (at kg = 0 it starts from the measurement; for kg = 1 .. d the sensor still gives the
measurement of sample 0). Both are ordinary (not inlined) kernels: the loop calls them only
with an estimator, and they add no compile time to the loop's own body.
"""

from __future__ import annotations

import math

from .._jit import at, kernel, view1, view2
from ..controllers.layout import IO_AT
from ..estimator import (DIFFERENCE, ESO, INITIAL_DQ_VARIANCE, INITIAL_Q_VARIANCE_FLOOR, INITIAL_W_VARIANCE, KALMAN,
                         LEVANT, LEVANT_LAMBDA)
from ..plants.kernels import cholesky_solve
from .bundles import LINE_ENTRY, LP_JOINTS, LS_AT, LoopParam


@kernel(inline=True)
def _sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@kernel(inline=True)
def _difference(first, z, h, alpha, x, i, n):
    if first:
        x[i + n] = 0.0  # the sensor starts at rest
    else:
        raw = (z - x[i]) / h
        x[i + n] = x[i + n] + alpha * (raw - x[i + n])
    x[i] = z


@kernel(inline=True)
def _kalman(first, z, z_dq, a, h, r, qa, qw, m, x, i, n, P):
    """One prediction-update of joint i's filter: m = 2 states (q, dq) or 3 (q, dq, w); P the
    joint's 3 x 3 covariance (row-major, at offset 0 of the view)."""
    if first:
        x[i], x[i + n], x[i + 2 * n] = z, z_dq, 0.0
        for j in range(9):
            P[j] = 0.0
        P[0] = max(r, INITIAL_Q_VARIANCE_FLOOR)
        P[4] = INITIAL_DQ_VARIANCE
        P[8] = INITIAL_W_VARIANCE if m == 3 else 0.0
        return
    hh = 0.5 * h * h
    w = x[i + 2 * n] if m == 3 else 0.0
    acc = a + w
    x[i] = x[i] + h * x[i + n] + hh * acc
    x[i + n] = x[i + n] + h * acc
    # P <- F P F^T + Q, F = [[1, h, h^2/2], [0, 1, h], [0, 0, 1]] (m = 2: the top-left block)
    f01, f02, f12 = h, (hh if m == 3 else 0.0), (h if m == 3 else 0.0)
    # the upper triangle of F P (rows 0 and 1; row 2 of F is [0, 0, 1]), then of (F P) F^T + Q:
    # Q is the acceleration error G = [h^2/2, h, 0] times qa, and w's step (h^2 qw)
    a00 = P[0] + f01 * P[3] + f02 * P[6]
    a01 = P[1] + f01 * P[4] + f02 * P[7]
    a02 = P[2] + f01 * P[5] + f02 * P[8]
    a11 = P[4] + f12 * P[7]
    a12 = P[5] + f12 * P[8]
    P[0] = a00 + a01 * f01 + a02 * f02 + qa * hh * hh
    P[1] = a01 + a02 * f12 + qa * hh * h
    P[2] = a02
    P[4] = a11 + a12 * f12 + qa * h * h
    P[5] = a12
    P[8] = P[8] + (qw * h * h if m == 3 else 0.0)
    P[3], P[6], P[7] = P[1], P[2], P[5]  # the lower triangle: P stays symmetric
    s = P[0] + r
    if not s > 0.0:
        return
    k0, k1, k2 = P[0] / s, P[1] / s, P[2] / s
    innovation = z - x[i]
    x[i] = x[i] + k0 * innovation
    x[i + n] = x[i + n] + k1 * innovation
    if m == 3:
        x[i + 2 * n] = x[i + 2 * n] + k2 * innovation
    # P <- (I - K H) P, H = [1, 0, 0]
    p0, p1, p2 = P[0], P[1], P[2]
    P[0] = p0 - k0 * p0
    P[1] = p1 - k0 * p1
    P[2] = p2 - k0 * p2
    P[4] = P[4] - k1 * p1
    P[5] = P[5] - k1 * p2
    P[8] = P[8] - k2 * p2
    P[3], P[6], P[7] = P[1], P[2], P[5]


@kernel(inline=True)
def _levant(first, z, z_dq, h, lipschitz, x, i, n):
    """Levant's second-order differentiator of the measured q, one Euler step of h."""
    if first:
        x[i], x[i + n], x[i + 2 * n] = z, z_dq, 0.0
        return
    l0, l1, l2 = LEVANT_LAMBDA
    e = x[i] - z
    v0 = -l0 * lipschitz ** (1.0 / 3.0) * abs(e) ** (2.0 / 3.0) * _sign(e) + x[i + n]
    d1 = x[i + n] - v0
    v1 = -l1 * math.sqrt(lipschitz) * math.sqrt(abs(d1)) * _sign(d1) + x[i + 2 * n]
    v2 = -l2 * lipschitz * _sign(x[i + 2 * n] - v1)
    x[i] = x[i] + h * v0
    x[i + n] = x[i + n] + h * v1
    x[i + 2 * n] = x[i + 2 * n] + h * v2


@kernel
def estimate(kg, n, X, lp, ls):
    kind = int(lp[LoopParam.ESTIMATOR])
    d = int(lp[LoopParam.DELAY])
    h = lp[LoopParam.PERIOD]
    xq, xdq = at(IO_AT.q, n), at(IO_AT.dq, n)
    x0, cov, line = at(LS_AT.x_hat, n), at(LS_AT.cov, n), at(LS_AT.line, n)
    first = kg == 0
    tm = max(kg - d, 0)  # the time of the measurement in X
    step = first or kg > d  # a new measurement (for kg = 1 .. d the sensor repeats sample 0's)
    x = view1(ls, x0, 3 * n)
    if step:
        acc = line + ((tm - 1) % (d + 1)) * LINE_ENTRY * n + 2 * n  # the acceleration applied over [tm - 1, tm]
        for i in range(n):
            z, z_dq = X[xq + i], X[xdq + i]
            if kind == DIFFERENCE:
                _difference(first, z, h, lp[LoopParam.ALPHA], x, i, n)
            elif kind == KALMAN or kind == ESO:
                a = 0.0 if first else ls[acc + i]
                _kalman(first, z, z_dq, a, h, lp[LP_JOINTS + n + i], lp[LoopParam.QA], lp[LoopParam.QW],
                        3 if kind == ESO else 2, x, i, n, view1(ls, cov + 9 * i, 9))
            elif kind == LEVANT:
                _levant(first, z, z_dq, h, lp[LoopParam.LIPSCHITZ], x, i, n)
    hh = 0.5 * h * h
    predict = lp[LoopParam.PREDICT] != 0.0 and kg > tm
    for i in range(n):
        q, v = x[i], x[i + n]
        if predict:  # carried over the delay: the accelerations applied at tm .. kg - 1
            w = x[i + 2 * n] if kind == ESO else 0.0
            for j in range(tm, kg):
                a = ls[line + (j % (d + 1)) * LINE_ENTRY * n + 2 * n + i] + w
                q = q + h * v + hh * a
                v = v + h * a
        X[xq + i] = q
        X[xdq + i] = v


@kernel
def record_acceleration(kg, tau, X, lp, ls):
    """The nominal model's acceleration M0^-1 (tau - b0) (M0, b0 in X) into the line's entry kg."""
    n = tau.shape[0]
    d = int(lp[LoopParam.DELAY])
    xM0, xb0 = at(IO_AT.M0, n), at(IO_AT.b0, n)
    wM, wr = at(LS_AT.work_M, n), at(LS_AT.work_r, n)
    out = at(LS_AT.line, n) + (kg % (d + 1)) * LINE_ENTRY * n + 2 * n
    for j in range(n * n):
        ls[wM + j] = X[xM0 + j]
    for i in range(n):
        ls[wr + i] = tau[i] - X[xb0 + i]
    cholesky_solve(view2(ls, wM, n, n), view1(ls, wr, n), view1(ls, out, n))
