"""The sampled-data loop driven from Python, for plants or nominal models that run in Python
(Pinocchio, MuJoCo, any RigidBodyModel through numpy RK4).

Each sample calls the compiled steps of [`fosmc.engines.step`][fosmc.engines.step] (the same code the compiled
loop inlines) around the Python parts: the nominal model, when it has no compiled form, and the
plant's ``step``. On a plant that can also run compiled, both engines give the same numbers.

With faults or an actuator lag ([`fosmc.faults`][fosmc.faults]) a plant with a compiled form runs the
compiled loop's own period (``actuated_period``); a Python plant steps under the delivered
torque of each plant step (``rows_step``), given as its disturbance rows with no held torque,
and holds a locked joint itself (``step(..., locked=mask)``, ``lock(q, dq, mask)`` for the stop
at the end of the period before the lock).
"""

from __future__ import annotations

import numpy as np

from ..controllers.layout import IO
from ..engines.bundles import ACTUATOR
from ..models.base import compiled_form_of
from .step import (actuate, actuated_period, control_step, inputs_step, lock_starts_step, rows_step, sense_step,
                   state_step, step_ids)


def run(sc, arrays, hold: int, status: np.ndarray, progress=None) -> None:
    """Advance ``arrays`` (a `fosmc.simulate.LoopArrays`) from sample 0; stops early with
    ``status`` set when a bound is crossed."""
    a, ctrl, run_spec = arrays, sc.controller, sc.spec
    n, N, h = ctrl.n, a.q.shape[0] - 1, run_spec.control_dt
    m, hp = run_spec.control_every, run_spec.plant_dt
    P, L, S, X = ctrl.P, ctrl.L, a.S, a.X
    form = compiled_form_of(ctrl.nominal)
    ids = step_ids(a.ref_kind, form, ctrl.handle, a.lp, ctrl.uses_coriolis)
    p_nominal = np.zeros(1) if form is None else form.params
    xq, xdq, xM0, xb0, xC0 = (IO.view(X, name, n) for name in ("q", "dq", "M0", "b0", "C0"))
    python_nominal = ctrl.nominal.mass_and_bias if form is None else None
    python_coriolis = ctrl.nominal.coriolis_matrix if form is None and ctrl.uses_coriolis else None
    step_plant = sc.plant.step
    held = np.empty((3, n))
    sub = np.empty((4, n))
    limit, lp, ls = a.limit, a.lp, a.ls
    every = max(N // 50, 1)
    ref = (a.ref_kind, a.rp, a.qd, a.dqd, a.ddqd, a.e1)
    hat = a.q_hat.shape[0] > 0
    actuated = run_spec.actuated
    if actuated:
        act = _Actuated(sc.plant, a, hold, m, h if m == 1 else hp)
    for k in range(N + 1):
        sense_step(k, a.q, a.dq, a.noise_q, a.noise_dq, X, lp, ls, ids, a.rp, a.qd, a.dqd, a.ddqd, a.e1, p_nominal)
        if hat:  # what the law reads (the compiled loop's log_estimate)
            a.q_hat[k], a.dq_hat[k] = xq, xdq
        if python_nominal is not None:
            python_nominal(xq, xdq, xM0, xb0)
            if python_coriolis is not None:
                xC0[:] = python_coriolis(xq, xdq)
        if control_step(ids, P, L, S, X, k, a.tau, a.tau_cmd, limit, lp, ls, a.s, a.e2, a.xi, status):
            return
        if actuated:
            actuate(k, k, a.faults, a.act, a.tau, a.tau_del)
        if k == N:
            break
        if actuated:
            act.period(k, a.q, a.dq)
        elif m == 1:
            inputs_step(hold, k, a.td_all, held)
            step_plant(a.q[k], a.dq[k], a.tau[k], held, h, a.q[k + 1], a.dq[k + 1])
        else:  # m integration steps over the control period, tau_k held
            sub[0], sub[1] = a.q[k], a.dq[k]
            for j in range(m):
                inputs_step(hold, k * m + j, a.td_all, held)
                step_plant(sub[0], sub[1], a.tau[k], held, hp, sub[2], sub[3])
                sub[0], sub[1] = sub[2], sub[3]
            a.q[k + 1], a.dq[k + 1] = sub[0], sub[1]
        if state_step(k + 1, a.q, a.dq, lp, status, *ref, X):
            return
        if progress is not None and k % every == 0:
            progress(k / N)
    status[0] = 0


class _Actuated:
    """The plant side of a run with faults or a lag: one control period, a lock's stop included."""

    def __init__(self, plant, a, hold: int, m: int, h: float):
        self.plant, self.a, self.hold, self.m, self.h = plant, a, hold, m, h
        n = a.q.shape[1]
        self.form = compiled_form_of(plant)
        self.w, self.Mw = np.empty((8, n)), np.empty((n, n))
        self.held, self.sub, self.zero = np.empty((3, n)), np.empty((4, n)), np.zeros(n)
        self.rows = ACTUATOR.view(a.act, "rows", n)
        self.locked = ACTUATOR.view(a.act, "locked", n)

    def period(self, k: int, q, dq) -> None:
        a, f, sub = self.a, self.form, self.sub
        if f is not None:
            actuated_period(f.code, f.handle, f.params, self.hold, k, self.m, self.h, q[k], dq[k], a.act, a.td_all,
                            self.held, sub, q[k + 1], dq[k + 1], self.w, self.Mw)
            return
        locked = self.locked.copy() if self.locked.any() else None
        sub[0], sub[1] = q[k], dq[k]
        for j in range(self.m):
            rows_step(self.hold, k * self.m + j, a.td_all, self.held, a.act)
            if locked is None:
                self.plant.step(sub[0], sub[1], self.zero, self.rows, self.h, sub[2], sub[3])
            else:
                self.plant.step(sub[0], sub[1], self.zero, self.rows, self.h, sub[2], sub[3], locked=locked)
            sub[0], sub[1] = sub[2], sub[3]
        q[k + 1], dq[k + 1] = sub[0], sub[1]
        if lock_starts_step(a.act, q.shape[1]):  # a joint locks at the next sample: it stops now
            self.plant.lock(q[k + 1], dq[k + 1], self.locked.copy())
