"""The whole closed loop as one compiled function, for any plant and nominal model that declare
a compiled form (the closed-form two-link arm, a CompiledModel) and any control law.

``closed_loop(span, settings, law, chain, models, inputs, logs, scratch, status)`` runs control
samples ``k_start .. k_end - 1`` (``span = (k_start, k_end, k0)``) of the sampled-data loop
(control period ``chain.lp[PERIOD]``; the plant integrates ``settings.m`` steps of
``settings.hp`` per period) (the steps of [`fosmc.engines.step`][fosmc.engines.step]) and writes every
signal into the caller's arrays; row k is sample ``k0 + k`` (``k0`` > 0 when the arrays hold one
chunk of a longer run; the disturbance, noise and precomputed-reference arrays are then passed
from row ``k0`` on). The bundles are the named tuples of [`fosmc.engines.bundles`][fosmc.engines.bundles], passed as
plain tuples (``loop_call``). All state
lives in arrays, so the loop can run in chunks (for progress reports) and resume. The law is
called by address and the models by code or address (`fosmc._jit`), so this one function
is compiled and cached once for every law and model. It releases the GIL.

When plant and nominal model are both the closed-form arm and the law reads the exact state
(``settings.shared``), the nominal model at the measured state and the plant's first RK4 stage
are evaluated at the same configuration q_k: its trigonometric terms are computed once for both
(the values are the ones each would compute; this saves 6 % of the paper run). Every other run
calls the plant's step ([`fosmc.engines.step.plant_period`][fosmc.engines.step.plant_period]) by address, once per
control period: a run that does not need it does not compile it.
"""

from __future__ import annotations

from .._jit import at, call_actuate, call_plant_period, kernel, view1, view2
from ..controllers.layout import IO_AT
from ..models.two_link import two_link_mass_bias_terms, two_link_rk4_terms, two_link_terms
from .bundles import Chain, Inputs, LawArrays, Logs, LoopParam, LoopSettings, Models, Scratch
from .step import (after_actuator, check_control, check_state, control, log_estimate, measure, nominal,
                   nominal_coriolis, plant_inputs, reference, saturate, tau_prev)


@kernel
def closed_loop(span, settings, law, chain, models, inputs, logs, scratch, status):
    # the bundles arrive as plain tuples (numba resolves the types of a named tuple of arrays
    # about 4 us more slowly per call) and are named again here, by the same classes
    k_start, k_end, k0 = span
    c, lg, la, ch = LoopSettings(*settings), Logs(*logs), LawArrays(*law), Chain(*chain)
    md, inp, sc = Models(*models), Inputs(*inputs), Scratch(*scratch)
    q, dq, qd, dqd, ddqd, e1 = lg.q, lg.dq, lg.qd, lg.dqd, lg.ddqd, lg.e1
    tau, tau_cmd, s, e2, xi = lg.tau, lg.tau_cmd, lg.s, lg.e2, lg.xi
    P, L, S, X = la.P, la.L, la.S, la.X
    limit, lp, ls, act, faults = ch.limit, ch.lp, ch.ls, ch.act, ch.faults
    p_true, p_nom = md.plant, md.nominal
    rp, td_all, noise_q, noise_dq = inp.rp, inp.td_all, inp.noise_q, inp.noise_dq
    rk_w, rk_M, held, sub = sc.rk_w, sc.rk_M, sc.held, sc.sub
    N = q.shape[0] - 1
    n = q.shape[1]
    h, hp, m = lp[LoopParam.PERIOD], c.hp, c.m
    max_tau = lp[LoopParam.MAX_TAU]
    shared, actuated = c.shared, c.actuate != 0
    prev = tau_prev(ls, n)
    xdq, xM0, xb0 = at(IO_AT.dq, n), at(IO_AT.M0, n), at(IO_AT.b0, n)
    c2 = s2 = c1 = c12 = 0.0
    for k in range(k_start, k_end):
        measure(k + k0, k, q, dq, noise_q, noise_dq, X, lp, ls, c.estimate)
        log_estimate(k, X, lg.q_hat, lg.dq_hat)
        reference(c.ref_kind, rp, (k + k0) * h, k, q, qd, dqd, ddqd, e1, X)
        if shared:
            c2, s2, c1, c12 = two_link_terms(q[k, 0], q[k, 1])
            two_link_mass_bias_terms(p_nom, c2, s2, c1, c12, view1(X, xdq, n), view2(X, xM0, n, n), view1(X, xb0, n))
        else:
            nominal(c.nominal_code, c.nominal_mass_bias, p_nom, X, n)
        nominal_coriolis(c.nominal_coriolis, p_nom, X, n)
        control(c.law, P, L, S, X, k, tau, s, e2, xi)
        if c.boxed:  # else tau_cmd is tau itself
            saturate(k, tau, tau_cmd, limit, lp[LoopParam.RATE], prev)
        if check_control(k, tau_cmd, s, max_tau, status):
            return
        after_actuator(k + k0, tau[k], X, lp, ls, c.record)
        if actuated:
            call_actuate(c.actuate, k + k0, k, faults, act, tau, lg.tau_del)
        if k == N:
            break
        if shared:
            td = plant_inputs(c.hold, k, td_all, held)
            two_link_rk4_terms(p_true, c2, s2, c1, c12, q[k], dq[k], tau[k], td, h, q[k + 1], dq[k + 1])
        else:  # actuated_period takes the actuator's vector where plant_period takes tau_k
            call_plant_period(c.plant_period, c.plant_code, c.plant_mass_bias, p_true, c.hold, k, m,
                              h if m == 1 else hp, q[k], dq[k], act if actuated else tau[k], td_all, held, sub,
                              q[k + 1], dq[k + 1], rk_w, rk_M)
        if check_state(k + 1, k0, q, dq, lp, status, c.ref_kind, rp, qd, dqd, ddqd, e1, X):
            return
    status[0] = 0


def loop_call(span, settings, law, chain, models, inputs, logs, scratch, status) -> None:
    """closed_loop with the bundles (the named tuples of fosmc.engines.bundles) passed as plain
    tuples, which numba types faster (the kernel names them again)."""
    closed_loop(span, tuple(settings), tuple(law), tuple(chain), tuple(models), tuple(inputs), tuple(logs),
                tuple(scratch), status)
