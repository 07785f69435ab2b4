"""The sampled-data loop driven from Python, for plants or nominal models that run in Python
(Pinocchio, MuJoCo, any RigidBodyModel through numpy RK4).

Each sample calls the compiled steps of [`fosmc.engines.step`][fosmc.engines.step] (the same code the compiled
loop inlines) around the Python parts: the nominal model, when it has no compiled form, and the
plant's ``step``. On a plant that can also run compiled, both engines give the same numbers.
"""

from __future__ import annotations

import numpy as np

from ..controllers.layout import IO
from ..models.base import compiled_form_of
from .step import control_step, inputs_step, sense_step, state_step, step_ids


def run(sc, arrays, hold: int, status: np.ndarray, progress=None) -> None:
    """Advance ``arrays`` (a `fosmc.simulate.LoopArrays`) from sample 0; stops early with
    ``status`` set when a bound is crossed."""
    a, ctrl, run_spec = arrays, sc.controller, sc.spec
    n, N, h = ctrl.n, a.q.shape[0] - 1, run_spec.control_dt
    m, hp = run_spec.control_every, run_spec.plant_dt
    P, L, S, X = ctrl.P, ctrl.L, a.S, a.X
    form = compiled_form_of(ctrl.nominal)
    ids = step_ids(a.ref_kind, form, ctrl.handle, a.lp)
    p_nominal = np.zeros(1) if form is None else form.params
    xq, xdq, xM0, xb0 = (IO.view(X, name, n) for name in ("q", "dq", "M0", "b0"))
    python_nominal = ctrl.nominal.mass_and_bias if form is None else None
    step_plant = sc.plant.step
    held = np.empty((3, n))
    sub = np.empty((4, n))
    limit, lp, ls = a.limit, a.lp, a.ls
    every = max(N // 50, 1)
    ref = (a.ref_kind, a.rp, a.qd, a.dqd, a.ddqd, a.e1)
    hat = a.q_hat.shape[0] > 0
    for k in range(N + 1):
        sense_step(k, a.q, a.dq, a.noise_q, a.noise_dq, X, lp, ls, ids, a.rp, a.qd, a.dqd, a.ddqd, a.e1, p_nominal)
        if hat:  # what the law reads (the compiled loop's log_estimate)
            a.q_hat[k], a.dq_hat[k] = xq, xdq
        if python_nominal is not None:
            python_nominal(xq, xdq, xM0, xb0)
        if control_step(ids, P, L, S, X, k, a.tau, a.tau_cmd, limit, lp, ls, a.s, a.e2, a.xi, status):
            return
        if k == N:
            break
        if m == 1:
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
