"""The whole closed loop as one compiled function: the two-link arm, and any closed-form model.

``two_link_loop`` runs samples ``k_start .. k_end - 1`` of the sampled-data loop of
:mod:`fosmc.simulate` (controller at t_k, RK4 over [t_k, t_k + h] with the torque held) and
writes every signal into the caller's arrays. All state lives in arrays, so the loop can be
run in chunks (for progress reports) and resumed. It calls the same kernels as the Python
path: ``two_link_mass_bias`` for the nominal model, ``control_step`` for the law and
``two_link_rk4`` for the plant, in the same order, so both paths give the same numbers.

``model_loop`` is the same loop for any :class:`~fosmc.models.compiled.CompiledModel`: its
``mass_bias`` kernel is called through a C callback (a first-class function typed by its
signature, so the loop is compiled and cached once for all models) and the RK4 stages solve
M a = tau - b by Cholesky on caller-owned scratch.

``status`` on return: [0] 0 = ran to k_end, 1 = stopped; [1] sample index; [2] signal code
(SIGNAL_NAMES); [3] component.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel
from .controllers.kernels import control_step
from .models.two_link import two_link_mass_bias, two_link_rk4

SIGNAL_NAMES = ("tau", "s", "q", "dq")
_NO_BOUND = math.inf  # s is only checked for being finite

# two_link_loop and model_loop share their per-step body (control_step + checks) line for line.
# It is not folded into one helper: that helper would take more than 30 arguments, which numba
# cannot inline, and a call per step costs about 10 ms per paper run.


@kernel(inline=True)
def _first_bad(x, bound):
    for i in range(x.shape[0]):
        if not abs(x[i]) <= bound:
            return i
    return -1


# Helpers stay under 30 arguments: CPython compiles longer calls as f(*args), which numba
# cannot inline.
@kernel(inline=True)
def _check_pair(k, x, y, bound_x, bound_y, code_x, status):
    """Bounds of x[k] (signal code_x) and y[k] (code_x + 1); True when the run must stop."""
    i = _first_bad(x[k], bound_x)
    if i >= 0:
        status[0], status[1], status[2], status[3] = 1, k, code_x, i
        return True
    i = _first_bad(y[k], bound_y)
    if i >= 0:
        status[0], status[1], status[2], status[3] = 1, k, code_x + 1, i
        return True
    return False


@kernel
def two_link_loop(
    k_start, k_end, p_true, p_nom,
    law, g, eta, adaptive, sw_code, sw_width, h, caputo, code, fp,
    fstate, fstate_c, z, g_prev, xi, x0, counter, work, M0, b0,
    qd, dqd, ddqd, td_all, q, dq, tau, s, e2, xi_log, max_state, max_tau, status,
):
    N = q.shape[0] - 1
    for k in range(k_start, k_end):
        two_link_mass_bias(p_nom, q[k], dq[k], M0, b0)
        control_step(law, g, eta, adaptive, sw_code, sw_width, h, caputo, code, fp, fstate, fstate_c, z, g_prev,
                     xi, x0, counter, work, q[k], dq[k], qd[k], dqd[k], ddqd[k], M0, b0, tau[k], s[k], e2[k], xi_log[k])
        if _check_pair(k, tau, s, max_tau, _NO_BOUND, 0, status):
            return
        if k == N:
            break
        two_link_rk4(p_true, q[k], dq[k], tau[k], td_all[2 * k : 2 * k + 3], h, q[k + 1], dq[k + 1])
        if _check_pair(k + 1, q, dq, max_state, max_state, 2, status):
            return
    status[0] = 0


@kernel(inline=True)
def _cholesky_solve(A, r, out):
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


@kernel(inline=True)
def _model_accel(mass_bias, p, q, v, tau, td, out, Mw, bw, rw):
    n = q.shape[0]
    mass_bias(p.ctypes, q.ctypes, v.ctypes, Mw.ctypes, bw.ctypes, n, p.shape[0])
    for i in range(n):
        rw[i] = tau[i] + td[i] - bw[i]
    _cholesky_solve(Mw, rw, out)


@kernel(inline=True)
def model_rk4(mass_bias, p, q, dq, tau, td, h, q_out, dq_out, w, Mw):
    """RK4 step for a compiled model; w: (8, n) scratch rows [a1, a2, a3, a4, qs, vs, b, r]."""
    n = q.shape[0]
    a1, a2, a3, a4, qs, vs, bw, rw = w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7]
    _model_accel(mass_bias, p, q, dq, tau, td[0], a1, Mw, bw, rw)
    for i in range(n):
        qs[i] = q[i] + 0.5 * h * dq[i]
        vs[i] = dq[i] + 0.5 * h * a1[i]
    _model_accel(mass_bias, p, qs, vs, tau, td[1], a2, Mw, bw, rw)
    for i in range(n):
        q_out[i] = dq[i] + 0.5 * h * a1[i]  # v2, kept for the position update
        qs[i] = q[i] + 0.5 * h * vs[i]
        vs[i] = dq[i] + 0.5 * h * a2[i]
    _model_accel(mass_bias, p, qs, vs, tau, td[1], a3, Mw, bw, rw)
    for i in range(n):
        dq_out[i] = vs[i]  # v3
        qs[i] = q[i] + h * vs[i]
        vs[i] = dq[i] + h * a3[i]
    _model_accel(mass_bias, p, qs, vs, tau, td[2], a4, Mw, bw, rw)
    for i in range(n):
        v2, v3, v4 = q_out[i], dq_out[i], vs[i]
        q_out[i] = q[i] + h / 6.0 * (dq[i] + 2.0 * v2 + 2.0 * v3 + v4)
        dq_out[i] = dq[i] + h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])


@kernel
def model_loop(
    mass_bias, nominal_bias, k_start, k_end, p_true, p_nom,
    law, g, eta, adaptive, sw_code, sw_width, h, caputo, code, fp,
    fstate, fstate_c, z, g_prev, xi, x0, counter, work, M0, b0, rk_w, rk_M,
    qd, dqd, ddqd, td_all, q, dq, tau, s, e2, xi_log, max_state, max_tau, status,
):
    """The loop for CompiledModel plants; ``mass_bias``/``nominal_bias`` are C callbacks."""
    N = q.shape[0] - 1
    n = q.shape[1]
    for k in range(k_start, k_end):
        nominal_bias(p_nom.ctypes, q[k].ctypes, dq[k].ctypes, M0.ctypes, b0.ctypes, n, p_nom.shape[0])
        control_step(law, g, eta, adaptive, sw_code, sw_width, h, caputo, code, fp, fstate, fstate_c, z, g_prev,
                     xi, x0, counter, work, q[k], dq[k], qd[k], dqd[k], ddqd[k], M0, b0, tau[k], s[k], e2[k], xi_log[k])
        if _check_pair(k, tau, s, max_tau, _NO_BOUND, 0, status):
            return
        if k == N:
            break
        model_rk4(mass_bias, p_true, q[k], dq[k], tau[k], td_all[2 * k : 2 * k + 3], h, q[k + 1], dq[k + 1], rk_w, rk_M)
        if _check_pair(k + 1, q, dq, max_state, max_state, 2, status):
            return
    status[0] = 0
