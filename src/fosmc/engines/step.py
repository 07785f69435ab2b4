"""The per-sample body of the sampled-data loop, shared by every engine.

One sample k, in order:

1. ``measure``: the controller's measurement of the state into the law's input vector X (layout
   `fosmc.controllers.layout.IO`): the true (q_k, dq_k) plus this sample's noise (``sense``), or through the sensor
   model (``sense_real``: encoder quantisation, a velocity signal or none, delay line); then the estimator
   ([`fosmc.engines.estimate`][fosmc.engines.estimate]), if any, puts its estimate in their place;
2. ``reference``: q_d, q_d', q_d'' at t_k into X (evaluated there when the reference has a
   compiled form, else copied from samples taken beforehand), and the logs q_d, q_d', e1 at k;
3. the nominal model at the measured state into X (``nominal``; engines with a Python-evaluated
   nominal model do this step from Python);
4. ``control``: the law's kernel, its outputs into the logs at k;
5. ``saturate``: the actuator's torque box (``actuator.torque_limit``) and slew limit
   (``actuator.rate_limit``): the law's command is logged as tau_cmd_k, the applied torque as
   tau_k;
6. ``check_control``: the command within bounds and s_k finite; ``after_actuator``: the
   estimator's record of the applied torque; with faults or a lag ([`fosmc.faults`][fosmc.faults]),
   ``actuate`` (called by address, ``LoopSettings.actuate``): the faults in effect, and the torque
   the actuator delivers at t_k into the log tau_del;
7. the plant over the control period [t_k, t_k + h_c] with tau_k held, in ``m = h_c / h_p``
   integration steps of h_p (``plant_period``; ``plant_inputs`` gives each step's disturbance
   rows: the RK4 stage samples, or tau_d held over the step), then ``check_state`` on
   (q_{k+1}, dq_{k+1}) (which, on a stop, also fills the reference row k+1 of the partial
   result).

The compiled loop inlines the small steps and calls the kernels (``plant_period``, the
estimator, the law) once per sample; the Python-driven engine calls the compiled wrappers at the
end of this module once per sample around its Python plant, so both run the same code. A new
loop feature (saturation, delay, ...) goes here, and every engine has it.

``status`` (int64[4]) on a stop: [0] = 1, [1] sample index, [2] signal code (SIGNAL_NAMES),
[3] component.
"""

from __future__ import annotations

import functools
import math

from .._jit import (ACTUATE_ARGS, ESTIMATE_ARGS, PLANT_PERIOD_ARGS, RECORD_ARGS, at, call_coriolis, call_estimate,
                   call_law, call_record, handle, handle_array, kernel, view1, view2)
from ..controllers.layout import IO_AT
from ..faults import BIAS, EFFECTIVENESS
from ..models.base import TWO_LINK
from ..models.two_link import two_link_rk4
from ..plants.kernels import held_rk4, lock_impact, mass_bias, model_rk4
from ..references import PRECOMPUTED, reference_eval
from .bundles import ACT_AT, LINE_ENTRY, LP_JOINTS, LS_AT, NO_CORIOLIS, Ids, LoopParam, PYTHON_NOMINAL
from .estimate import estimate, record_acceleration

SIGNAL_NAMES = ("tau", "s", "q", "dq")
_NO_BOUND = math.inf  # s is only checked for being finite
HOLD_STAGE, HOLD_STEP = 0, 1


@kernel(inline=True)
def _first_bad(x, bound):
    for i in range(x.shape[0]):
        if not abs(x[i]) <= bound:
            return i
    return -1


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


@kernel(inline=True)
def sense(k, q, dq, noise_q, noise_dq, X):
    """X.q, X.dq <- q_k + noise_q[k], dq_k + noise_dq[k] (no noise: empty noise arrays)."""
    n = q.shape[1]
    xq, xdq = at(IO_AT.q, n), at(IO_AT.dq, n)
    if noise_q.shape[0] > 0:
        for i in range(n):
            X[xq + i] = q[k, i] + noise_q[k, i]
            X[xdq + i] = dq[k, i] + noise_dq[k, i]
    else:
        for i in range(n):
            X[xq + i] = q[k, i]
            X[xdq + i] = dq[k, i]


@kernel(inline=True)
def sense_real(kg, k, q, dq, noise_q, noise_dq, X, lp, ls):
    """The measurement chain, for sample kg of the run (row k of the arrays): q_k (+ noise)
    rounded to the encoder step, and dq_k (+ noise) where the sensor has a velocity signal (0
    where it has none, ``sensor.velocity = "none"``); then the delay line: the law's side reads
    the measurement of sample kg - delay (the first one before that exists)."""
    n = q.shape[1]
    d = int(lp[LoopParam.DELAY])
    no_velocity = lp[LoopParam.NO_VELOCITY] != 0.0
    line = at(LS_AT.line, n)
    put = line + (kg % (d + 1)) * LINE_ENTRY * n
    noisy = noise_q.shape[0] > 0
    for i in range(n):
        x = q[k, i] + noise_q[k, i] if noisy else q[k, i]
        res = lp[LP_JOINTS + i]  # joint i's encoder step
        if res > 0.0:
            x = res * math.floor(x / res + 0.5)
        if no_velocity:
            v = 0.0
        else:
            v = dq[k, i] + noise_dq[k, i] if noisy else dq[k, i]
        ls[put + i] = x
        ls[put + n + i] = v
    get = line + (max(kg - d, 0) % (d + 1)) * LINE_ENTRY * n
    xq, xdq = at(IO_AT.q, n), at(IO_AT.dq, n)
    for i in range(n):
        X[xq + i] = ls[get + i]
        X[xdq + i] = ls[get + n + i]


@kernel(inline=True)
def measure(kg, k, q, dq, noise_q, noise_dq, X, lp, ls, est):
    """sense (the true state, perhaps with white noise) or, with a real sensor, sense_real;
    then the estimator, if any (``est``: its handle, estimator_handles), replaces the
    measurement in X with its estimate."""
    if lp[LoopParam.REAL_SENSOR] != 0.0:
        sense_real(kg, k, q, dq, noise_q, noise_dq, X, lp, ls)
    else:
        sense(k, q, dq, noise_q, noise_dq, X)
    if lp[LoopParam.ESTIMATOR] != 0.0:
        call_estimate(est, kg, q.shape[1], X, lp, ls)


@kernel(inline=True)
def log_estimate(k, X, q_hat, dq_hat):
    """What the law read at sample k (the estimate) into the logs q_hat, dq_hat (none: (0, n))."""
    if q_hat.shape[0] > 0:
        n = q_hat.shape[1]
        xq, xdq = at(IO_AT.q, n), at(IO_AT.dq, n)
        for i in range(n):
            q_hat[k, i] = X[xq + i]
            dq_hat[k, i] = X[xdq + i]


@kernel(inline=True)
def after_actuator(kg, tau_k, X, lp, ls, rec):
    """The estimator's record of the applied torque tau_k (the model's acceleration), when it
    uses one (``rec``: the handle, estimator_handles)."""
    if lp[LoopParam.USES_MODEL] != 0.0:
        call_record(rec, kg, tau_k, X, lp, ls)


@kernel(inline=True)
def reference(kind, rp, t, k, q, qd, dqd, ddqd, e1, X):
    """q_d, q_d', q_d'' at t = t_k into X.qd, X.dqd, X.ddqd and q_d[k], q_d'[k], e1[k] = q[k] -
    q_d[k] into the logs; ``kind`` PRECOMPUTED copies row k of (qd, dqd, ddqd) instead."""
    n = q.shape[1]
    xqd, xdqd, xddqd = at(IO_AT.qd, n), at(IO_AT.dqd, n), at(IO_AT.ddqd, n)
    if kind == PRECOMPUTED:
        for i in range(n):
            X[xqd + i] = qd[k, i]
            X[xdqd + i] = dqd[k, i]
            X[xddqd + i] = ddqd[k, i]
    else:
        reference_eval(kind, rp, t, view1(X, xqd, n), view1(X, xdqd, n), view1(X, xddqd, n))
        for i in range(n):
            qd[k, i] = X[xqd + i]
            dqd[k, i] = X[xdqd + i]
    for i in range(n):
        e1[k, i] = q[k, i] - qd[k, i]


@kernel(inline=True)
def nominal(code, handle, p, X, n):
    """M0 and b0 of the nominal model (compiled form code/handle/p) at the measured state in X."""
    mass_bias(code, handle, p, view1(X, at(IO_AT.q, n), n), view1(X, at(IO_AT.dq, n), n),
              view2(X, at(IO_AT.M0, n), n, n), view1(X, at(IO_AT.b0, n), n))


@kernel(inline=True)
def nominal_coriolis(handle, p, X, n):
    """C0(q, dq) of the nominal model at the measured state in X into X.C0, by its Coriolis
    kernel's address (laws that read it, ``uses_coriolis``; ``handle`` NO_CORIOLIS for the others,
    which skip it: the loop compiles no Coriolis code for them)."""
    if handle != NO_CORIOLIS:
        call_coriolis(handle, p, view1(X, at(IO_AT.q, n), n), view1(X, at(IO_AT.dq, n), n),
                      view2(X, at(IO_AT.C0, n), n, n))


@kernel(inline=True)
def control(law, P, L, S, X, k, tau, s, e2, xi):
    """One law step (inputs already in X), its outputs into the logs at row k."""
    n = tau.shape[1]
    call_law(law, P, L, S, X)
    xtau, xs, xe2, xxi = at(IO_AT.tau, n), at(IO_AT.s, n), at(IO_AT.e2, n), at(IO_AT.xi, n)
    for i in range(n):
        tau[k, i] = X[xtau + i]
        s[k, i] = X[xs + i]
        e2[k, i] = X[xe2 + i]
    for i in range(3):
        xi[k, i] = X[xxi + i]


@kernel(inline=True)
def saturate(k, tau, tau_cmd, limit, rate_h, prev):
    """tau_cmd[k] <- the law's torque; tau[k] <- it clipped per joint to [-limit, limit] and,
    with a rate limit (rate_h = rate_limit * h finite), to prev +- rate_h, prev the torque
    applied at the last sample (0 before the first): the torque the actuator applies. An
    infinite limit leaves it unchanged; NaN stays NaN."""
    for i in range(tau.shape[1]):
        x = tau[k, i]
        tau_cmd[k, i] = x
        lo, hi = -limit[i], limit[i]
        if rate_h < math.inf:
            lo = max(lo, prev[i] - rate_h)
            hi = min(hi, prev[i] + rate_h)
        if x > hi:
            tau[k, i] = hi
        elif x < lo:
            tau[k, i] = lo
        prev[i] = tau[k, i]


@kernel(inline=True)
def check_control(k, tau_cmd, s, max_tau, status):
    """The law's commanded torque within max_tau and s_k finite (a saturated actuator does not
    hide a command that diverges)."""
    return _check_pair(k, tau_cmd, s, max_tau, _NO_BOUND, 0, status)


@kernel(inline=True)
def check_state(k, k0, q, dq, lp, status, ref_kind, rp, qd, dqd, ddqd, e1, X):
    """Bounds of q[k], dq[k] (lp's MAX_STATE); on a stop also the reference row k, so the
    partial result's last row is complete. True when the run must stop. Row k is sample k0 + k
    (k0 > 0 when the arrays hold one chunk of a run)."""
    bound = lp[LoopParam.MAX_STATE]
    if _check_pair(k, q, dq, bound, bound, 2, status):
        reference(ref_kind, rp, (k + k0) * lp[LoopParam.PERIOD], k, q, qd, dqd, ddqd, e1, X)
        return True
    return False


@kernel(inline=True)
def tau_prev(ls, n):
    """The loop state's last applied torque (the rate limit's reference)."""
    return view1(ls, at(LS_AT.tau_prev, n), n)


@kernel(inline=True)
def copy_row(src, dst):
    for i in range(src.shape[0]):
        dst[i] = src[i]


@kernel(inline=True)
def plant_inputs(hold, k, td_all, held):
    """The three disturbance rows of step k: td_all[2k : 2k + 3] (stage samples), or tau_d(t_k)
    copied into ``held`` (3, n) for every stage."""
    if hold == HOLD_STAGE:
        return td_all[2 * k : 2 * k + 3]
    for r in range(3):
        for i in range(held.shape[1]):
            held[r, i] = td_all[2 * k, i]
    return held[0:3]


@kernel
def plant_period(code, mb, p, hold, k, m, h, q, dq, tau, td_all, held, sub, q_out, dq_out, w, Mw):
    """The plant over control period k: from (q, dq), with tau held, m RK4 steps of h into
    (q_out, dq_out); sub: (4, n) scratch rows. A kernel of its own, called by the loop, not
    inlined into it: the RK4 steps of every plant form are most of the loop's code, and numba's
    IR inlining, which reprocesses an inlined function at each of its call sites, made them most
    of the loop's compile time (docs/performance.md, "Compile time"). One call per period costs
    little next to m RK4 steps."""
    copy_row(q, sub[0])
    copy_row(dq, sub[1])
    if code == TWO_LINK:  # the branch taken once per period, not once per step
        for j in range(m):
            two_link_rk4(p, sub[0], sub[1], tau, plant_inputs(hold, k * m + j, td_all, held), h, sub[2], sub[3])
            copy_row(sub[2], sub[0])
            copy_row(sub[3], sub[1])
    else:
        for j in range(m):
            model_rk4(mb, p, sub[0], sub[1], tau, plant_inputs(hold, k * m + j, td_all, held), h, sub[2], sub[3], w, Mw)
            copy_row(sub[2], sub[0])
            copy_row(sub[3], sub[1])
    copy_row(sub[0], q_out)
    copy_row(sub[1], dq_out)


@kernel(inline=True)
def faults_at(kg, faults, act, n):
    """The faults in effect at sample kg into act: the gain and bias of the rows of
    fosmc.faults.fault_table whose first sample is <= kg (later rows replacing earlier ones), the
    joints locked by then (act's lock_at), and kg itself. A lock's stop (the impact) is made by
    the plant's period before it (actuated_period), or before the run for a lock at t = 0."""
    gain, bias, locked, lock_at = at(ACT_AT.gain, n), at(ACT_AT.bias, n), at(ACT_AT.locked, n), at(ACT_AT.lock_at, n)
    act[at(ACT_AT.sample, n)] = kg
    for i in range(n):
        act[gain + i] = 1.0
        act[bias + i] = 0.0
        act[locked + i] = 1.0 if act[lock_at + i] <= kg else 0.0
    for r in range(faults.shape[0]):
        if int(faults[r, 2]) > kg:
            break  # rows are sorted by first sample
        kind, i = int(faults[r, 0]), int(faults[r, 1])
        if kind == EFFECTIVENESS:
            act[gain + i] = faults[r, 3]
        elif kind == BIAS:
            act[bias + i] = faults[r, 3]


@kernel(inline=True)
def deliver(k, tau, tau_del, act):
    """act's u <- tau[k] (the boxed torque, held over the period); without a lag the motor's
    torque y is u at once; tau_del[k] <- gain y + bias, the torque delivered at t_k."""
    n = tau.shape[1]
    u, y, gain, bias, decay = (at(ACT_AT.u, n), at(ACT_AT.y, n), at(ACT_AT.gain, n), at(ACT_AT.bias, n),
                               at(ACT_AT.decay, n))
    for i in range(n):
        act[u + i] = tau[k, i]
        if act[decay + i] == 0.0:
            act[y + i] = tau[k, i]
        tau_del[k, i] = act[gain + i] * act[y + i] + act[bias + i]


@kernel(inline=True)
def stage_rows(td, act, n):
    """act's rows <- td (tau_d at the three RK4 stages of one plant step) plus the delivered
    torque there: the lag's exact solution y(t) = u + (y_0 - u) exp(-(t - t_0)/T) at the
    stage times, times the gain, plus the bias; y advances to the step's end. Returns rows."""
    u, y, gain, bias = at(ACT_AT.u, n), at(ACT_AT.y, n), at(ACT_AT.gain, n), at(ACT_AT.bias, n)
    dh, df = at(ACT_AT.decay_half, n), at(ACT_AT.decay, n)
    rows = view2(act, at(ACT_AT.rows, n), 3, n)
    for i in range(n):
        ui, y0, g, b = act[u + i], act[y + i], act[gain + i], act[bias + i]
        ym = ui + (y0 - ui) * act[dh + i]
        ye = ui + (y0 - ui) * act[df + i]
        rows[0, i] = td[0, i] + (g * y0 + b)
        rows[1, i] = td[1, i] + (g * ym + b)
        rows[2, i] = td[2, i] + (g * ye + b)
        act[y + i] = ye
    return rows


@kernel
def actuate(kg, k, faults, act, tau, tau_del):
    """The actuator at sample kg (row k of the logs), after the law and the box: the faults in
    effect (faults_at), then the delivered torque (deliver). A kernel of its own, called by
    address: a run without faults or a lag does not compile it."""
    faults_at(kg, faults, act, tau.shape[1])
    deliver(k, tau, tau_del, act)


@functools.cache
def actuate_handle() -> int:
    return handle(actuate, ACTUATE_ARGS)


@kernel(inline=True)
def lock_starts(act, n):
    """True when a joint locks at the sample after act's: locked <- the joints locked then."""
    nxt = act[at(ACT_AT.sample, n)] + 1.0
    locked, lock_at = at(ACT_AT.locked, n), at(ACT_AT.lock_at, n)
    starts = False
    for i in range(n):
        if act[lock_at + i] == nxt:
            act[locked + i] = 1.0
            starts = True
    return starts


@kernel
def actuated_period(code, mb, p, hold, k, m, h, q, dq, act, td_all, held, sub, q_out, dq_out, w, Mw):
    """plant_period for a run with faults or a lag (the same arguments, ``act`` where
    plant_period takes tau): m RK4 steps of any compiled model under the delivered torque
    (stage_rows), the locked joints held (fosmc.plants.kernels.held_rk4); when a joint locks at
    the next sample, its stop (lock_impact) on the state at the period's end."""
    n = q.shape[0]
    locked = view1(act, at(ACT_AT.locked, n), n)
    copy_row(q, sub[0])
    copy_row(dq, sub[1])
    for j in range(m):
        rows = stage_rows(plant_inputs(hold, k * m + j, td_all, held), act, n)
        held_rk4(code, mb, p, sub[0], sub[1], rows, locked, h, sub[2], sub[3], w, Mw)
        copy_row(sub[2], sub[0])
        copy_row(sub[3], sub[1])
    if lock_starts(act, n):
        lock_impact(code, mb, p, sub[0], sub[1], locked, w, Mw)
    copy_row(sub[0], q_out)
    copy_row(sub[1], dq_out)


@functools.cache
def actuated_period_handle() -> int:
    """actuated_period's handle (compiled on the first run with faults or a lag)."""
    return handle(actuated_period, PLANT_PERIOD_ARGS)


@functools.cache
def plant_period_handle() -> int:
    """plant_period's handle for the compiled loop (compiled on the first call)."""
    return handle(plant_period, PLANT_PERIOD_ARGS)


def estimator_handles(lp) -> tuple[int, int]:
    """The handles of the estimator's two kernels that the loop settings ``lp`` call (0 for
    one they do not call; each compiled on its first use)."""
    return (handle(estimate, ESTIMATE_ARGS) if lp[LoopParam.ESTIMATOR] != 0.0 else 0,
            handle(record_acceleration, RECORD_ARGS) if lp[LoopParam.USES_MODEL] != 0.0 else 0)


# --- the same steps called from Python, once per sample (the Python-driven engine) ----------
def coriolis_handle(nominal_form, uses_coriolis: bool) -> int:
    """Ids.CORIOLIS / LoopSettings.nominal_coriolis: the nominal model's Coriolis handle for a
    law that reads C0 (compiled here on first use), NO_CORIOLIS otherwise or for a model
    evaluated from Python (its caller fills C0)."""
    if not uses_coriolis or nominal_form is None:
        return NO_CORIOLIS
    return nominal_form.coriolis_handle()


def step_ids(ref_kind: int, nominal_form, law_handle, lp=None, uses_coriolis: bool = False):
    """The ``ids`` vector (layout Ids) of the steps below: the reference kind, the nominal
    model's compiled form (None: evaluated from Python, PYTHON_NOMINAL), the law's handle and,
    for the loop settings ``lp`` (None: no estimator), the estimator's (estimator_handles), and
    the nominal's Coriolis kernel for a law that reads C0."""
    est, rec = (0, 0) if lp is None else estimator_handles(lp)
    by_slot = {Ids.REF_KIND: ref_kind, Ids.NOMINAL_CODE: PYTHON_NOMINAL if nominal_form is None else nominal_form.code,
               Ids.NOMINAL: 0 if nominal_form is None else nominal_form.handle, Ids.LAW: law_handle,
               Ids.ESTIMATE: est, Ids.RECORD: rec, Ids.CORIOLIS: coriolis_handle(nominal_form, uses_coriolis)}
    return handle_array([by_slot[k] for k in Ids])



# Arguments stay flat arrays: numba unboxes a tuple argument more slowly than the same arrays
# passed one by one, and these run once per sample.
@kernel
def sense_step(k, q, dq, noise_q, noise_dq, X, lp, ls, ids, rp, qd, dqd, ddqd, e1, p_nominal):
    """measure + reference, then the nominal model unless ids[NOMINAL_CODE] is PYTHON_NOMINAL
    (the caller then evaluates it from Python)."""
    measure(k, k, q, dq, noise_q, noise_dq, X, lp, ls, ids[Ids.ESTIMATE])
    reference(ids[Ids.REF_KIND], rp, k * lp[LoopParam.PERIOD], k, q, qd, dqd, ddqd, e1, X)
    if ids[Ids.NOMINAL_CODE] != PYTHON_NOMINAL:
        nominal(ids[Ids.NOMINAL_CODE], ids[Ids.NOMINAL], p_nominal, X, q.shape[1])
        nominal_coriolis(ids[Ids.CORIOLIS], p_nominal, X, q.shape[1])


@kernel
def control_step(ids, P, L, S, X, k, tau, tau_cmd, limit, lp, ls, s, e2, xi, status):
    """control + saturate + check_control, then after_actuator; True when the run must stop."""
    control(ids[Ids.LAW], P, L, S, X, k, tau, s, e2, xi)
    saturate(k, tau, tau_cmd, limit, lp[LoopParam.RATE], tau_prev(ls, tau.shape[1]))
    if check_control(k, tau_cmd, s, lp[LoopParam.MAX_TAU], status):
        return True
    after_actuator(k, tau[k], X, lp, ls, ids[Ids.RECORD])
    return False


@kernel
def state_step(k, q, dq, lp, status, ref_kind, rp, qd, dqd, ddqd, e1, X):
    return check_state(k, 0, q, dq, lp, status, ref_kind, rp, qd, dqd, ddqd, e1, X)


@kernel
def inputs_step(hold, k, td_all, held):
    """plant_inputs copied into ``held`` (Python plants take one (3, n) array)."""
    rows = plant_inputs(hold, k, td_all, held)
    if hold == HOLD_STAGE:
        for r in range(3):
            for i in range(held.shape[1]):
                held[r, i] = rows[r, i]


@kernel
def lock_starts_step(act, n):
    """lock_starts called from Python (a Python plant, after its period)."""
    return lock_starts(act, n)


@kernel
def rows_step(hold, k, td_all, held, act):
    """stage_rows of plant step k (plant_inputs, then the delivered torque) for a Python plant:
    it steps under act's rows with no held torque."""
    stage_rows(plant_inputs(hold, k, td_all, held), act, held.shape[1])


@kernel
def impact_step(code, mb, p, q, dq, locked, w, Mw):
    """lock_impact called from Python: the joints ``locked`` stop (a lock at t = 0)."""
    lock_impact(code, mb, p, q, dq, locked, w, Mw)
