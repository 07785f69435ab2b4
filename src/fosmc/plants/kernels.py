"""Compiled plant steps: classical RK4 over one integration step with the torque held.

``plant_step`` dispatches on the plant's [`CompiledForm`][fosmc.models.base.CompiledForm] code: the
closed-form two-link arm (scalar RK4, ``two_link_rk4``) or any model given by a
``mass_bias`` kernel called by address (``model_rk4``: M a = tau + tau_d - b solved by
Cholesky on caller-owned scratch). ``mass_bias`` dispatches the same way for the nominal model.
"""

from __future__ import annotations

import numpy as np

from .._jit import call_mass_bias, kernel
from ..models.base import TWO_LINK
from ..models.two_link import two_link_mass_bias, two_link_rk4


@kernel(inline=True)
def mass_bias(code, h, p, q, dq, M, b):
    """M(q) and b = C(q, dq) dq + G(q) of a model in compiled form (code, handle h, params p)."""
    if code == TWO_LINK:
        two_link_mass_bias(p, q, dq, M, b)
    else:
        call_mass_bias(h, p, q, dq, M, b)


@kernel(inline=True)
def cholesky_solve(A, r, out):
    """Solve A x = r for symmetric positive definite A (overwritten by its Cholesky factor)."""
    n = r.shape[0]
    for j in range(n):
        d = A[j, j]
        for m in range(j):
            d -= A[j, m] * A[j, m]
        A[j, j] = np.sqrt(d)
        for i in range(j + 1, n):
            v = A[i, j]
            for m in range(j):
                v -= A[i, m] * A[j, m]
            A[i, j] = v / A[j, j]
    for i in range(n):
        v = r[i]
        for m in range(i):
            v -= A[i, m] * out[m]
        out[i] = v / A[i, i]
    for i in range(n - 1, -1, -1):
        v = out[i]
        for m in range(i + 1, n):
            v -= A[m, i] * out[m]
        out[i] = v / A[i, i]


@kernel
def _model_accel(h, p, q, v, tau, td, out, Mw, bw, rw):
    n = q.shape[0]
    call_mass_bias(h, p, q, v, Mw, bw)
    for i in range(n):
        rw[i] = tau[i] + td[i] - bw[i]
    cholesky_solve(Mw, rw, out)


@kernel(inline=True)
def model_rk4(mb, p, q, dq, tau, td, h, q_out, dq_out, w, Mw):
    """RK4 step for a mass_bias kernel at handle mb; w: (8, n) scratch rows [a1, a2, a3, a4, qs, vs, b, r]."""
    n = q.shape[0]
    a1, a2, a3, a4, qs, vs, bw, rw = w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7]
    _model_accel(mb, p, q, dq, tau, td[0], a1, Mw, bw, rw)
    for i in range(n):
        qs[i] = q[i] + 0.5 * h * dq[i]
        vs[i] = dq[i] + 0.5 * h * a1[i]
    _model_accel(mb, p, qs, vs, tau, td[1], a2, Mw, bw, rw)
    for i in range(n):
        q_out[i] = dq[i] + 0.5 * h * a1[i]  # v2, kept for the position update
        qs[i] = q[i] + 0.5 * h * vs[i]
        vs[i] = dq[i] + 0.5 * h * a2[i]
    _model_accel(mb, p, qs, vs, tau, td[1], a3, Mw, bw, rw)
    for i in range(n):
        dq_out[i] = vs[i]  # v3
        qs[i] = q[i] + h * vs[i]
        vs[i] = dq[i] + h * a3[i]
    _model_accel(mb, p, qs, vs, tau, td[2], a4, Mw, bw, rw)
    for i in range(n):
        v2, v3, v4 = q_out[i], dq_out[i], vs[i]
        q_out[i] = q[i] + h / 6.0 * (dq[i] + 2.0 * v2 + 2.0 * v3 + v4)
        dq_out[i] = dq[i] + h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])


@kernel(inline=True)
def plant_step(code, mb, p, q, dq, tau, td, h, q_out, dq_out, w, Mw):
    """One RK4 step of length h from (q, dq) with tau held and tau_d = td[0], td[1], td[2] at
    t, t + h/2, t + h."""
    if code == TWO_LINK:
        two_link_rk4(p, q, dq, tau, td, h, q_out, dq_out)
    else:
        model_rk4(mb, p, q, dq, tau, td, h, q_out, dq_out, w, Mw)


@kernel
def step_plant(code, mb, p, q, dq, tau, td, h, q_out, dq_out, w, Mw):
    """plant_step called from Python (the compiled plants' ``step``)."""
    plant_step(code, mb, p, q, dq, tau, td, h, q_out, dq_out, w, Mw)


@kernel(inline=True)
def hold_locked(M, r, locked):
    """M, r of M x = r with each locked joint's row and column replaced by the identity's and
    its r by 0: the solution is 0 for them and M_FF^-1 r_F for the others (exactly the reduced
    system of the free joints)."""
    n = r.shape[0]
    for i in range(n):
        if locked[i] != 0.0:
            for j in range(n):
                M[i, j] = 0.0
                M[j, i] = 0.0
            M[i, i] = 1.0
            r[i] = 0.0


@kernel
def _held_accel(code, mb, p, q, v, force, locked, out, Mw, bw, rw):
    """The acceleration under the generalized force ``force`` (tau + tau_d) with the locked
    joints held (fosmc.faults)."""
    n = q.shape[0]
    mass_bias(code, mb, p, q, v, Mw, bw)
    for i in range(n):
        rw[i] = force[i] - bw[i]
    hold_locked(Mw, rw, locked)
    cholesky_solve(Mw, rw, out)


@kernel(inline=True)
def held_rk4(code, mb, p, q, dq, rows, locked, h, q_out, dq_out, w, Mw):
    """RK4 step of any compiled model (code, mb, p) under the generalized force rows[0], rows[1],
    rows[2] at t, t + h/2, t + h (no separate held torque), the locked joints held: their
    velocity stays 0 and their position exactly what it was. w: (8, n) scratch rows."""
    n = q.shape[0]
    a1, a2, a3, a4, qs, vs, bw, rw = w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7]
    _held_accel(code, mb, p, q, dq, rows[0], locked, a1, Mw, bw, rw)
    for i in range(n):
        qs[i] = q[i] + 0.5 * h * dq[i]
        vs[i] = dq[i] + 0.5 * h * a1[i]
    _held_accel(code, mb, p, qs, vs, rows[1], locked, a2, Mw, bw, rw)
    for i in range(n):
        q_out[i] = dq[i] + 0.5 * h * a1[i]
        qs[i] = q[i] + 0.5 * h * vs[i]
        vs[i] = dq[i] + 0.5 * h * a2[i]
    _held_accel(code, mb, p, qs, vs, rows[1], locked, a3, Mw, bw, rw)
    for i in range(n):
        dq_out[i] = vs[i]
        qs[i] = q[i] + h * vs[i]
        vs[i] = dq[i] + h * a3[i]
    _held_accel(code, mb, p, qs, vs, rows[2], locked, a4, Mw, bw, rw)
    for i in range(n):
        v2, v3, v4 = q_out[i], dq_out[i], vs[i]
        q_out[i] = q[i] + h / 6.0 * (dq[i] + 2.0 * v2 + 2.0 * v3 + v4)
        dq_out[i] = dq[i] + h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])


@kernel
def lock_impact(code, mb, p, q, dq, locked, w, Mw):
    """dq <- the velocity after the joints ``locked`` stop (a plastic impact, fosmc.faults.impact):
    0 for them, M_FF dq_F+ = (M dq)_F for the others. w: (8, n) scratch rows."""
    n = q.shape[0]
    bw, rw, out = w[6], w[7], w[0]
    mass_bias(code, mb, p, q, dq, Mw, bw)
    for i in range(n):
        v = 0.0
        for j in range(n):
            v += Mw[i, j] * dq[j]
        rw[i] = v
    hold_locked(Mw, rw, locked)
    cholesky_solve(Mw, rw, out)
    for i in range(n):
        dq[i] = out[i]
