"""The compiled dynamics of a kinematic tree (imports numba; the layout is in
[`fosmc.models.tree`][fosmc.models.tree]).

``tree_mass_bias(p, q, dq, M, b)`` is a ``mass_bias`` kernel ([`fosmc.models.compiled`][fosmc.models.compiled]):
M by the composite-rigid-body algorithm, b = C dq + G (+ friction) by the recursive
Newton-Euler algorithm with q'' = 0 and gravity as an upward acceleration of the base
(Featherstone, *Rigid Body Dynamics Algorithms*, 2008, ch. 5-6). Spatial vectors are kept as
pairs of 3-vectors in each body's joint frame: motion (omega, v of the frame origin), force
(moment n about the origin, force f), inertia (mass m, first moment h = m c, rotational inertia
Ibar about the origin). The per-body working data lives in a stack buffer (the loops run
without numba's runtime, so the kernel may not allocate).
"""

from __future__ import annotations

import math

from .._jit import kernel, stack_vector
from .tree import (ARMATURE, AXIS, COULOMB, FIRST, HEAD, INERTIA, KIND, MASS, MAX_JOINTS, PARENT, POS, PRISMATIC, ROT,
                   SMOOTHING, STRIDE, VISCOUS)

# per-body working data in the stack buffer
_E, _R, _OM, _V, _AL, _AC, _N, _F, _CM, _CH, _CI = 0, 9, 12, 15, 18, 21, 24, 27, 30, 31, 34
_WS = 43
_SCRATCH = MAX_JOINTS * _WS  # a module constant: numba sees a literal, as stack_vector needs


@kernel(inline=True)
def _cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@kernel(inline=True)
def _get3(a, o):
    return a[o], a[o + 1], a[o + 2]


@kernel(inline=True)
def _set3(a, o, x, y, z):
    a[o], a[o + 1], a[o + 2] = x, y, z


@kernel(inline=True)
def _mat(a, o, x, y, z):
    """A x, A the row-major 3x3 at a[o:o+9]."""
    return (a[o] * x + a[o + 1] * y + a[o + 2] * z, a[o + 3] * x + a[o + 4] * y + a[o + 5] * z,
            a[o + 6] * x + a[o + 7] * y + a[o + 8] * z)


@kernel(inline=True)
def _mat_t(a, o, x, y, z):
    """A^T x."""
    return (a[o] * x + a[o + 3] * y + a[o + 6] * z, a[o + 1] * x + a[o + 4] * y + a[o + 7] * z,
            a[o + 2] * x + a[o + 5] * y + a[o + 8] * z)


@kernel(inline=True)
def _force_to_parent(w, wo, nx, ny, nz, fx, fy, fz):
    """A force (moment n about the origin, f) on the body at w[wo], in its parent's joint frame:
    (E n + r x E f, E f)."""
    fx, fy, fz = _mat(w, wo + _E, fx, fy, fz)
    nx, ny, nz = _mat(w, wo + _E, nx, ny, nz)
    rx, ry, rz = _get3(w, wo + _R)
    tx, ty, tz = _cross(rx, ry, rz, fx, fy, fz)
    return nx + tx, ny + ty, nz + tz, fx, fy, fz


@kernel(inline=True)
def _placement(p, o, qk, w, wo):
    """The body's rotation E (body axes in the parent's joint frame) and origin r (in the
    parent's joint frame) at joint angle / displacement qk, into w[wo + _E], w[wo + _R]."""
    ax, ay, az = _get3(p, o + AXIS)
    if p[o + KIND] == PRISMATIC:
        for i in range(9):
            w[wo + _E + i] = p[o + ROT + i]
        dx, dy, dz = _mat(p, o + ROT, ax * qk, ay * qk, az * qk)
        _set3(w, wo + _R, p[o + POS] + dx, p[o + POS + 1] + dy, p[o + POS + 2] + dz)
        return
    c, s = math.cos(qk), math.sin(qk)
    t = 1.0 - c
    # Rodrigues: Rj = c I + s [a]x + (1 - c) a a^T; E = R_placement Rj
    j00, j01, j02 = c + t * ax * ax, t * ax * ay - s * az, t * ax * az + s * ay
    j10, j11, j12 = t * ay * ax + s * az, c + t * ay * ay, t * ay * az - s * ax
    j20, j21, j22 = t * az * ax - s * ay, t * az * ay + s * ax, c + t * az * az
    for i in range(3):
        r0, r1, r2 = p[o + ROT + 3 * i], p[o + ROT + 3 * i + 1], p[o + ROT + 3 * i + 2]
        w[wo + _E + 3 * i] = r0 * j00 + r1 * j10 + r2 * j20
        w[wo + _E + 3 * i + 1] = r0 * j01 + r1 * j11 + r2 * j21
        w[wo + _E + 3 * i + 2] = r0 * j02 + r1 * j12 + r2 * j22
    for i in range(3):
        w[wo + _R + i] = p[o + POS + i]


@kernel(inline=True)
def _to_body(w, wo, rx, ry, rz, ax, ay, az, bx, by, bz):
    """A motion (a, b) of the parent's joint frame (angular part a, linear b at its origin) in the
    body's joint frame at w[wo]: (E^T a, E^T (b + a x r))."""
    tx, ty, tz = _cross(ax, ay, az, rx, ry, rz)
    return _mat_t(w, wo + _E, ax, ay, az) + _mat_t(w, wo + _E, bx + tx, by + ty, bz + tz)


@kernel(inline=True)
def _inertia_times(p, o, wx, wy, wz, ux, uy, uz):
    """The body's spatial inertia times the motion (w, u): (Ibar w + h x u, m u - h x w)."""
    m = p[o + MASS]
    hx, hy, hz = _get3(p, o + FIRST)
    ix, iy, iz = _mat(p, o + INERTIA, wx, wy, wz)
    tx, ty, tz = _cross(hx, hy, hz, ux, uy, uz)
    sx, sy, sz = _cross(hx, hy, hz, wx, wy, wz)
    return ix + tx, iy + ty, iz + tz, m * ux - sx, m * uy - sy, m * uz - sz


@kernel
def tree_mass_bias(p, q, dq, M, b):
    """M(q) and b = C(q, dq) dq + G(q) + friction(dq) of the tree packed in p (module docstring)."""
    n = int(p[0])
    gx, gy, gz = p[1], p[2], p[3]
    w = stack_vector(_SCRATCH)
    # forward pass: placements, velocities, accelerations (base: -g), body forces
    for k in range(n):
        o, wo = HEAD + k * STRIDE, k * _WS
        par = int(p[o + PARENT])
        _placement(p, o, q[k], w, wo)
        if par < 0:
            opx, opy, opz, vpx, vpy, vpz = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
            apx, apy, apz, cpx, cpy, cpz = 0.0, 0.0, 0.0, -gx, -gy, -gz
        else:
            po = par * _WS
            opx, opy, opz = _get3(w, po + _OM)
            vpx, vpy, vpz = _get3(w, po + _V)
            apx, apy, apz = _get3(w, po + _AL)
            cpx, cpy, cpz = _get3(w, po + _AC)
        rx, ry, rz = _get3(w, wo + _R)
        ax, ay, az = _get3(p, o + AXIS)
        u = dq[k]
        omx, omy, omz, vx, vy, vz = _to_body(w, wo, rx, ry, rz, opx, opy, opz, vpx, vpy, vpz)
        alx, aly, alz, acx, acy, acz = _to_body(w, wo, rx, ry, rz, apx, apy, apz, cpx, cpy, cpz)
        if p[o + KIND] == PRISMATIC:  # S dq = (0, a dq); V x (S dq) = (0, omega x a dq)
            vx, vy, vz = vx + ax * u, vy + ay * u, vz + az * u
            tx, ty, tz = _cross(omx, omy, omz, ax * u, ay * u, az * u)
            acx, acy, acz = acx + tx, acy + ty, acz + tz
        else:  # S dq = (a dq, 0); V x (S dq) = (omega x a dq, v x a dq)
            omx, omy, omz = omx + ax * u, omy + ay * u, omz + az * u
            tx, ty, tz = _cross(omx, omy, omz, ax * u, ay * u, az * u)
            alx, aly, alz = alx + tx, aly + ty, alz + tz
            tx, ty, tz = _cross(vx, vy, vz, ax * u, ay * u, az * u)
            acx, acy, acz = acx + tx, acy + ty, acz + tz
        _set3(w, wo + _OM, omx, omy, omz)
        _set3(w, wo + _V, vx, vy, vz)
        _set3(w, wo + _AL, alx, aly, alz)
        _set3(w, wo + _AC, acx, acy, acz)
        # F = I A + V x* (I V), I V = (Ibar omega + h x v, m v - h x omega)
        nIx, nIy, nIz, fIx, fIy, fIz = _inertia_times(p, o, omx, omy, omz, vx, vy, vz)
        nx, ny, nz, fx, fy, fz = _inertia_times(p, o, alx, aly, alz, acx, acy, acz)
        tx, ty, tz = _cross(omx, omy, omz, nIx, nIy, nIz)
        sx, sy, sz = _cross(vx, vy, vz, fIx, fIy, fIz)
        _set3(w, wo + _N, nx + tx + sx, ny + ty + sy, nz + tz + sz)
        tx, ty, tz = _cross(omx, omy, omz, fIx, fIy, fIz)
        _set3(w, wo + _F, fx + tx, fy + ty, fz + tz)
        # the composite inertia starts as the body's own
        w[wo + _CM] = p[o + MASS]
        hx, hy, hz = _get3(p, o + FIRST)
        _set3(w, wo + _CH, hx, hy, hz)
        for i in range(9):
            w[wo + _CI + i] = p[o + INERTIA + i]
    # backward pass: joint forces into b, body forces and composite inertias into the parents
    for k in range(n - 1, -1, -1):
        o, wo = HEAD + k * STRIDE, k * _WS
        par = int(p[o + PARENT])
        ax, ay, az = _get3(p, o + AXIS)
        nx, ny, nz = _get3(w, wo + _N)
        fx, fy, fz = _get3(w, wo + _F)
        u = dq[k]
        eps = p[o + SMOOTHING]
        if eps > 0.0:
            sgn = math.tanh(u / eps)  # the smooth Coulomb model
        else:
            sgn = 1.0 if u > 0.0 else (-1.0 if u < 0.0 else 0.0)
        along = ax * fx + ay * fy + az * fz if p[o + KIND] == PRISMATIC else ax * nx + ay * ny + az * nz
        b[k] = along + p[o + VISCOUS] * u + p[o + COULOMB] * sgn
        if par < 0:
            continue
        po = par * _WS
        nx, ny, nz, fx, fy, fz = _force_to_parent(w, wo, nx, ny, nz, fx, fy, fz)
        _set3(w, po + _N, w[po + _N] + nx, w[po + _N + 1] + ny, w[po + _N + 2] + nz)
        _set3(w, po + _F, w[po + _F] + fx, w[po + _F + 1] + fy, w[po + _F + 2] + fz)
        rx, ry, rz = _get3(w, wo + _R)
        # composite inertia to the parent (parallel axes), with h_r = E h: h' = h_r + m r,
        # Ibar' = E Ibar E^T + 2 (r.h_r) I - h_r r^T - r h_r^T + m (|r|^2 I - r r^T)
        m = w[wo + _CM]
        hx, hy, hz = _mat(w, wo + _E, w[wo + _CH], w[wo + _CH + 1], w[wo + _CH + 2])
        rh, rr = rx * hx + ry * hy + rz * hz, rx * rx + ry * ry + rz * rz
        w[po + _CM] += m
        _set3(w, po + _CH, w[po + _CH] + hx + m * rx, w[po + _CH + 1] + hy + m * ry, w[po + _CH + 2] + hz + m * rz)
        rv = (rx, ry, rz)
        hv = (hx, hy, hz)
        for i in range(3):  # row i of E Ibar E^T, as (E Ibar)_i. E^T: Ibar E^T's column j is Ibar E_j.
            e0, e1, e2 = w[wo + _E + 3 * i], w[wo + _E + 3 * i + 1], w[wo + _E + 3 * i + 2]
            t0 = e0 * w[wo + _CI] + e1 * w[wo + _CI + 3] + e2 * w[wo + _CI + 6]
            t1 = e0 * w[wo + _CI + 1] + e1 * w[wo + _CI + 4] + e2 * w[wo + _CI + 7]
            t2 = e0 * w[wo + _CI + 2] + e1 * w[wo + _CI + 5] + e2 * w[wo + _CI + 8]
            for j in range(3):
                acc = t0 * w[wo + _E + 3 * j] + t1 * w[wo + _E + 3 * j + 1] + t2 * w[wo + _E + 3 * j + 2]
                acc += -hv[i] * rv[j] - rv[i] * hv[j] - m * rv[i] * rv[j]
                if i == j:
                    acc += 2.0 * rh + m * rr
                w[po + _CI + 3 * i + j] += acc
    # M: column k is the composite inertia of k times S_k, carried to the root; joints in
    # different branches do not couple
    for k in range(n):
        for j in range(n):
            M[k, j] = 0.0
    for k in range(n):
        o, wo = HEAD + k * STRIDE, k * _WS
        ax, ay, az = _get3(p, o + AXIS)
        hx, hy, hz = _get3(w, wo + _CH)
        if p[o + KIND] == PRISMATIC:  # (h x a, m a)
            nx, ny, nz = _cross(hx, hy, hz, ax, ay, az)
            mk = w[wo + _CM]
            fx, fy, fz = mk * ax, mk * ay, mk * az
            M[k, k] = ax * fx + ay * fy + az * fz + p[o + ARMATURE]
        else:  # (Ibar a, a x h)
            nx, ny, nz = _mat(w, wo + _CI, ax, ay, az)
            fx, fy, fz = _cross(ax, ay, az, hx, hy, hz)
            M[k, k] = ax * nx + ay * ny + az * nz + p[o + ARMATURE]
        j = k
        while True:
            oj = HEAD + j * STRIDE
            par = int(p[oj + PARENT])
            if par < 0:
                break
            nx, ny, nz, fx, fy, fz = _force_to_parent(w, j * _WS, nx, ny, nz, fx, fy, fz)
            j = par
            op = HEAD + j * STRIDE
            bx, by, bz = _get3(p, op + AXIS)
            v = bx * fx + by * fy + bz * fz if p[op + KIND] == PRISMATIC else bx * nx + by * ny + bz * nz
            M[k, j] = v
            M[j, k] = v


# the Slotine-Li pass keeps the reference velocity W in the slots the composite inertia uses above
_WOM, _WV = _CM, _CM + 3


@kernel(inline=True)
def _sl_pass(p, q, dq, wr, ar, gravity, tau, w):
    """tau <- M(q) ar + C(q, dq) wr (+ G(q) when ``gravity``), without friction, in one
    recursive pass with two velocities (Slotine-Li): body velocities V from dq, reference
    velocities W from wr, accelerations A = J ar + dJ wr (the base: -g), body forces
    F = I A + B(V) W with B(V) W = (V x* I W + W x* I V - I (V x W)) / 2, the C whose
    dM/dt - 2 C is skew-symmetric (Christoffel's), as Pinocchio's computeCoriolisMatrix;
    B(V) V = V x* I V gives back the recursive Newton-Euler algorithm."""
    n = int(p[0])
    gx, gy, gz = (p[1], p[2], p[3]) if gravity else (0.0, 0.0, 0.0)
    for k in range(n):
        o, wo = HEAD + k * STRIDE, k * _WS
        par = int(p[o + PARENT])
        _placement(p, o, q[k], w, wo)
        if par < 0:
            opx, opy, opz, vpx, vpy, vpz = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
            rpx, rpy, rpz, upx, upy, upz = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
            apx, apy, apz, cpx, cpy, cpz = 0.0, 0.0, 0.0, -gx, -gy, -gz
        else:
            po = par * _WS
            opx, opy, opz = _get3(w, po + _OM)
            vpx, vpy, vpz = _get3(w, po + _V)
            rpx, rpy, rpz = _get3(w, po + _WOM)
            upx, upy, upz = _get3(w, po + _WV)
            apx, apy, apz = _get3(w, po + _AL)
            cpx, cpy, cpz = _get3(w, po + _AC)
        rx, ry, rz = _get3(w, wo + _R)
        ax, ay, az = _get3(p, o + AXIS)
        u, ur, a = dq[k], wr[k], ar[k]
        # the parent's motions in the body's frame
        omx, omy, omz, vx, vy, vz = _to_body(w, wo, rx, ry, rz, opx, opy, opz, vpx, vpy, vpz)
        wmx, wmy, wmz, wvx, wvy, wvz = _to_body(w, wo, rx, ry, rz, rpx, rpy, rpz, upx, upy, upz)
        alx, aly, alz, acx, acy, acz = _to_body(w, wo, rx, ry, rz, apx, apy, apz, cpx, cpy, cpz)
        if p[o + KIND] == PRISMATIC:  # S x = (0, a x); V x (S ur) = (0, omega x a ur)
            vx, vy, vz = vx + ax * u, vy + ay * u, vz + az * u
            wvx, wvy, wvz = wvx + ax * ur, wvy + ay * ur, wvz + az * ur
            tx, ty, tz = _cross(omx, omy, omz, ax * ur, ay * ur, az * ur)
            acx, acy, acz = acx + tx + ax * a, acy + ty + ay * a, acz + tz + az * a
        else:  # S x = (a x, 0); V x (S ur) = (omega x a ur, v x a ur)
            omx, omy, omz = omx + ax * u, omy + ay * u, omz + az * u
            wmx, wmy, wmz = wmx + ax * ur, wmy + ay * ur, wmz + az * ur
            tx, ty, tz = _cross(omx, omy, omz, ax * ur, ay * ur, az * ur)
            alx, aly, alz = alx + tx + ax * a, aly + ty + ay * a, alz + tz + az * a
            tx, ty, tz = _cross(vx, vy, vz, ax * ur, ay * ur, az * ur)
            acx, acy, acz = acx + tx, acy + ty, acz + tz
        _set3(w, wo + _OM, omx, omy, omz)
        _set3(w, wo + _V, vx, vy, vz)
        _set3(w, wo + _WOM, wmx, wmy, wmz)
        _set3(w, wo + _WV, wvx, wvy, wvz)
        _set3(w, wo + _AL, alx, aly, alz)
        _set3(w, wo + _AC, acx, acy, acz)
        # F = I A + (V x* (I W) + W x* (I V) - I (V x W)) / 2
        nA, nAy, nAz, fA, fAy, fAz = _inertia_times(p, o, alx, aly, alz, acx, acy, acz)
        nW, nWy, nWz, fW, fWy, fWz = _inertia_times(p, o, wmx, wmy, wmz, wvx, wvy, wvz)
        nV, nVy, nVz, fV, fVy, fVz = _inertia_times(p, o, omx, omy, omz, vx, vy, vz)
        # V x W = (omega x omega_w, omega x v_w + v x omega_w)
        cx, cy, cz = _cross(omx, omy, omz, wmx, wmy, wmz)
        dx, dy, dz = _cross(omx, omy, omz, wvx, wvy, wvz)
        ex, ey, ez = _cross(vx, vy, vz, wmx, wmy, wmz)
        nX, nXy, nXz, fX, fXy, fXz = _inertia_times(p, o, cx, cy, cz, dx + ex, dy + ey, dz + ez)
        # motion x* force: (omega x n + v x f, omega x f)
        t1 = _cross(omx, omy, omz, nW, nWy, nWz)
        t2 = _cross(vx, vy, vz, fW, fWy, fWz)
        t3 = _cross(wmx, wmy, wmz, nV, nVy, nVz)
        t4 = _cross(wvx, wvy, wvz, fV, fVy, fVz)
        t5 = _cross(omx, omy, omz, fW, fWy, fWz)
        t6 = _cross(wmx, wmy, wmz, fV, fVy, fVz)
        _set3(w, wo + _N, nA + 0.5 * (t1[0] + t2[0] + t3[0] + t4[0] - nX),
              nAy + 0.5 * (t1[1] + t2[1] + t3[1] + t4[1] - nXy), nAz + 0.5 * (t1[2] + t2[2] + t3[2] + t4[2] - nXz))
        _set3(w, wo + _F, fA + 0.5 * (t5[0] + t6[0] - fX), fAy + 0.5 * (t5[1] + t6[1] - fXy),
              fAz + 0.5 * (t5[2] + t6[2] - fXz))
    for k in range(n - 1, -1, -1):
        o, wo = HEAD + k * STRIDE, k * _WS
        par = int(p[o + PARENT])
        ax, ay, az = _get3(p, o + AXIS)
        nx, ny, nz = _get3(w, wo + _N)
        fx, fy, fz = _get3(w, wo + _F)
        along = ax * fx + ay * fy + az * fz if p[o + KIND] == PRISMATIC else ax * nx + ay * ny + az * nz
        tau[k] = along + p[o + ARMATURE] * ar[k]
        if par < 0:
            continue
        po = par * _WS
        nx, ny, nz, fx, fy, fz = _force_to_parent(w, wo, nx, ny, nz, fx, fy, fz)
        _set3(w, po + _N, w[po + _N] + nx, w[po + _N + 1] + ny, w[po + _N + 2] + nz)
        _set3(w, po + _F, w[po + _F] + fx, w[po + _F + 1] + fy, w[po + _F + 2] + fz)


@kernel
def tree_passivity(p, q, dq, wr, ar, tau):
    """tau <- M(q) ar + C(q, dq) wr + G(q) of the tree packed in p, in one Slotine-Li pass
    (friction excluded)."""
    _sl_pass(p, q, dq, wr, ar, True, tau, stack_vector(_SCRATCH))


@kernel
def tree_coriolis(p, q, dq, C):
    """C(q, dq) of the tree packed in p, column by column: C e_j is the Slotine-Li pass with
    wr = e_j, ar = 0 and no gravity (n passes)."""
    n = int(p[0])
    w = stack_vector(_SCRATCH)
    unit, zero, col = stack_vector(MAX_JOINTS), stack_vector(MAX_JOINTS), stack_vector(MAX_JOINTS)
    for i in range(n):
        unit[i] = 0.0
        zero[i] = 0.0
    for j in range(n):
        unit[j] = 1.0
        _sl_pass(p, q, dq, unit, zero, False, col, w)
        for i in range(n):
            C[i, j] = col[i]
        unit[j] = 0.0
