"""The whole closed loop as one compiled function, for any plant and nominal model that declare
a compiled form (the closed-form two-link arm, a CompiledModel) and any control law.

``closed_loop`` runs control samples ``k_start .. k_end - 1`` of the sampled-data loop (control
period ``h``; the plant integrates ``m`` steps of ``hp`` per period) (the steps of
:mod:`fosmc.engines.step`, inlined) and writes every signal into the caller's arrays; row k is
sample ``k0 + k`` (``k0`` > 0 when the arrays hold one chunk of a longer run whose logs are
thinned, ``sim.log_every``; the disturbance, noise and precomputed-reference arrays are then
passed from row ``k0`` on). All state
lives in arrays, so the loop can run in chunks (for progress reports) and resume. The law is
called by address and the models by code or address (:mod:`fosmc._jit`), so this one function
is compiled and cached once for every law and model. It releases the GIL.

When plant and nominal model are both the closed-form arm and the measurement is exact, the
nominal model at the measured state and the plant's first RK4 stage are evaluated at the same
configuration q_k: its trigonometric terms are computed once for both (the values are the ones
each would compute; this saves 6 % of the paper run).
"""

from __future__ import annotations

from .._jit import kernel, view1, view2
from ..models.base import TWO_LINK
from ..models.two_link import two_link_mass_bias_terms, two_link_rk4_terms, two_link_terms
from ..plants.kernels import plant_step
from .step import (LOOP_RATE, LOOP_REAL_SENSOR, check_control, check_state, control, copy_row, measure, nominal,
                   plant_inputs, reference, saturate)

# codes: [plant code, nominal code, disturbance hold, reference kind, 1 when a torque box or a
# rate limit acts (tau_cmd is then its own array; without one it is tau itself)]; handles: [law,
# plant mass_bias, nominal mass_bias]; bounds: [max |q|, |dq|; max |tau|]; lp, ls: the sensor's
# and actuator's settings and state (RunSpec.loop_params, loop_state)


@kernel
def closed_loop(
    k_start, k_end, k0, h, hp, m, codes, handles, bounds, limit, lp, ls, p_true, p_nom, rp, P, L, S, X, rk_w, rk_M, held,
    sub,
    td_all, noise_q, noise_dq, q, dq, qd, dqd, ddqd, e1, tau, tau_cmd, s, e2, xi, status,
):
    N = q.shape[0] - 1
    n = q.shape[1]
    plant_code, nominal_code, hold, ref_kind, boxed = codes[0], codes[1], codes[2], codes[3], codes[4] == 1
    law, plant_mb, nominal_mb = handles[0], handles[1], handles[2]
    max_state, max_tau = bounds[0], bounds[1]
    exact = lp[LOOP_REAL_SENSOR] == 0.0
    shared = plant_code == TWO_LINK and nominal_code == TWO_LINK and noise_q.shape[0] == 0 and m == 1 and exact
    o = 5 * n + n * n
    c2 = s2 = c1 = c12 = 0.0
    for k in range(k_start, k_end):
        measure(k + k0, k, h, q, dq, noise_q, noise_dq, X, lp, ls)
        reference(ref_kind, rp, (k + k0) * h, k, q, qd, dqd, ddqd, e1, X)
        if shared:
            c2, s2, c1, c12 = two_link_terms(q[k, 0], q[k, 1])
            two_link_mass_bias_terms(p_nom, c2, s2, c1, c12, view1(X, n, n), view2(X, 5 * n, n, n), view1(X, o, n))
        else:
            nominal(nominal_code, nominal_mb, p_nom, X, n)
        control(law, P, L, S, X, k, tau, s, e2, xi)
        if boxed:  # else tau_cmd is tau itself
            saturate(k, tau, tau_cmd, limit, lp[LOOP_RATE], ls)
        if check_control(k, tau_cmd, s, max_tau, status):
            return
        if k == N:
            break
        if m == 1:
            td = plant_inputs(hold, k, td_all, held)
            if shared:
                two_link_rk4_terms(p_true, c2, s2, c1, c12, q[k], dq[k], tau[k], td, h, q[k + 1], dq[k + 1])
            else:
                plant_step(plant_code, plant_mb, p_true, q[k], dq[k], tau[k], td, h, q[k + 1], dq[k + 1], rk_w, rk_M)
        else:  # m integration steps over the control period, tau_k held
            copy_row(q[k], sub[0])
            copy_row(dq[k], sub[1])
            for j in range(m):
                td = plant_inputs(hold, k * m + j, td_all, held)
                plant_step(plant_code, plant_mb, p_true, sub[0], sub[1], tau[k], td, hp, sub[2], sub[3], rk_w, rk_M)
                copy_row(sub[2], sub[0])
                copy_row(sub[3], sub[1])
            copy_row(sub[0], q[k + 1])
            copy_row(sub[1], dq[k + 1])
        if check_state(k + 1, k0, q, dq, max_state, status, ref_kind, rp, h, qd, dqd, ddqd, e1, X):
            return
    status[0] = 0
