"""The whole closed loop of the two-link arm as one compiled function.

``two_link_loop`` runs samples ``k_start .. k_end - 1`` of the sampled-data loop of
:mod:`fosmc.simulate` (controller at t_k, RK4 over [t_k, t_k + h] with the torque held) and
writes every signal into the caller's arrays. All state lives in arrays, so the loop can be
run in chunks (for progress reports) and resumed. It calls the same kernels as the Python
path: ``two_link_mass_bias`` for the nominal model, ``control_step`` for the law and
``two_link_rk4`` for the plant, in the same order, so both paths give the same numbers.

``status`` on return: [0] 0 = ran to k_end, 1 = stopped; [1] sample index; [2] signal code
(SIGNAL_NAMES); [3] component.
"""

from __future__ import annotations

from ._jit import kernel

from .controllers.kernels import control_step
from .models.two_link import two_link_mass_bias, two_link_rk4

SIGNAL_NAMES = ("tau", "s", "q", "dq")


@kernel(inline=True)
def _first_bad(x, bound):
    for i in range(x.shape[0]):
        if not abs(x[i]) <= bound:
            return i
    return -1


@kernel
def two_link_loop(
    k_start, k_end, p_true, p_nom,
    law, g, eta, adaptive, sw_code, sw_width, h, caputo, code, fp,
    fstate, fstate_c, z, g_prev, xi, x0, counter, work, M0, b0,
    qd, dqd, ddqd, td_all, q, dq, tau, s, e2, xi_log, max_state, max_tau, status,
):
    N = q.shape[0] - 1
    inf = 1e308 * 10.0
    for k in range(k_start, k_end):
        two_link_mass_bias(p_nom, q[k], dq[k], M0, b0)
        control_step(law, g, eta, adaptive, sw_code, sw_width, h, caputo, code, fp, fstate, fstate_c, z, g_prev,
                     xi, x0, counter, work, q[k], dq[k], qd[k], dqd[k], ddqd[k], M0, b0, tau[k], s[k], e2[k], xi_log[k])
        i = _first_bad(tau[k], max_tau)
        if i >= 0:
            status[0], status[1], status[2], status[3] = 1, k, 0, i
            return
        i = _first_bad(s[k], inf)
        if i >= 0:
            status[0], status[1], status[2], status[3] = 1, k, 1, i
            return
        if k == N:
            break
        two_link_rk4(p_true, q[k], dq[k], tau[k], td_all[2 * k : 2 * k + 3], h, q[k + 1], dq[k + 1])
        i = _first_bad(q[k + 1], max_state)
        if i >= 0:
            status[0], status[1], status[2], status[3] = 1, k + 1, 2, i
            return
        i = _first_bad(dq[k + 1], max_state)
        if i >= 0:
            status[0], status[1], status[2], status[3] = 1, k + 1, 3, i
            return
    status[0] = 0
