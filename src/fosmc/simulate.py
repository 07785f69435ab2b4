"""The one fixed-step sampled-data loop (SPEC 8.2).

At every sample t_k = k dt the controller reads (q_k, dq_k) and the reference, computes tau_k,
and the plant advances over [t_k, t_k + dt] by RK4 with tau_k held (zero-order hold) and
tau_d(t) evaluated at the RK4 stage times. The controller also runs at the last sample so that
every signal has K = N + 1 samples.
"""

from __future__ import annotations

import math
import warnings
from typing import Any, Callable

import numpy as np

from .errors import DivergenceError, ShapeError, StepSizeWarning
from .loop import SIGNAL_NAMES, _first_bad, model_loop, two_link_loop
from .models.two_link import TwoLinkArm
from .plants.rk4 import CompiledModelPlant, CompiledTwoLinkPlant
from .references import sample as sample_reference
from .result import Result

ENGINES = ("auto", "compiled", "python")
HOLDS = ("stage", "step")


def compiled_available(plant, controller) -> bool:
    """True when plant and nominal model can run inside a compiled loop: the two-link arm's own
    loop, or the model-generic loop for CompiledModel plants (any nominal model with a callback)."""
    if isinstance(plant, CompiledTwoLinkPlant) and isinstance(controller.nominal, TwoLinkArm):
        return True
    return isinstance(plant, CompiledModelPlant) and hasattr(controller.nominal, "callback")


def simulate(
    plant,
    controller,
    reference,
    disturbance,
    *,
    dt: float,
    t_final: float,
    q0,
    dq0,
    max_abs_state: float = 1e4,
    max_abs_torque: float = 1e9,
    metadata: dict[str, Any] | None = None,
    progress: Callable[[float], None] | None = None,
    engine: str = "auto",
    disturbance_hold: str = "auto",
    measurement_noise: tuple[float, float] = (0.0, 0.0),
    noise_seed: int = 0,
) -> Result:
    """Run one closed loop and return its :class:`Result`.

    Raises :class:`DivergenceError` (with ``.result`` holding everything computed so far) when
    q, dq, tau or s becomes non-finite or |q|, |dq| exceed ``max_abs_state`` or |tau| exceeds
    ``max_abs_torque``. Warns (:class:`StepSizeWarning`) when ``dt`` is in the region where the
    controller's sampled loop is known to ring or diverge. ``progress`` is called with the
    completed fraction about every 2 % of the run.

    ``engine``: ``compiled`` runs the whole loop in one compiled function (two-link arm with a
    two-link nominal model), ``python`` steps plant and controller from Python (any plant),
    ``auto`` picks ``compiled`` where it is available. Both give the same numbers.

    ``disturbance_hold``: ``stage`` evaluates tau_d at the RK4 stage times, ``step`` holds
    tau_d(t_k) over the step (what a MuJoCo plant does), ``auto`` takes the plant's
    ``disturbance_hold`` attribute (``stage`` if it has none).

    ``measurement_noise = (std_q, std_dq)``: the controller reads q + N(0, std_q^2) and
    dq + N(0, std_dq^2), white per sample and joint, seeded by ``noise_seed``; the logged q, dq
    are the true state. Noisy runs use the Python-driven engine.
    """
    if engine not in ENGINES:
        raise ValueError(f"engine = {engine!r} is not one of {ENGINES}")
    plant_hold = getattr(plant, "disturbance_hold", "stage")
    hold = plant_hold if disturbance_hold == "auto" else disturbance_hold
    if hold not in HOLDS:
        raise ValueError(f"disturbance.hold = {disturbance_hold!r} is not one of {('auto', *HOLDS)}")
    if hold == "stage" and plant_hold == "step":
        raise ValueError(f"disturbance.hold = 'stage' is not possible with {type(plant).__name__}: "
                         "it holds the disturbance over each step (use 'step' or 'auto')")
    std_q, std_dq = (float(v) for v in measurement_noise)
    if not (std_q >= 0 and std_dq >= 0 and math.isfinite(std_q + std_dq)):
        raise ValueError(f"sim.noise_q, sim.noise_dq = {measurement_noise!r} are out of range: must be >= 0")
    noisy = std_q > 0 or std_dq > 0
    can_compile = compiled_available(plant, controller) and hold == "stage" and not noisy
    use_compiled = can_compile if engine == "auto" else engine == "compiled"
    if use_compiled and not can_compile:
        raise ValueError("engine = 'compiled' needs a CompiledTwoLinkPlant with a TwoLinkArm nominal model, "
                         "or a CompiledModelPlant with a compiled nominal model, disturbance_hold = 'stage' "
                         "and no measurement noise")
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"sim.dt = {dt!r} is out of range: must be > 0")
    if not (t_final > 0 and math.isfinite(t_final)):
        raise ValueError(f"sim.t_final = {t_final!r} is out of range: must be > 0")
    n = controller.n
    N = int(round(t_final / dt))
    q0 = np.asarray(q0, dtype=float)
    dq0 = np.asarray(dq0, dtype=float)
    for name, v in (("initial.q0", q0), ("initial.dq0", dq0)):
        if v.shape != (n,):
            raise ShapeError(f"{name} must have shape ({n},), got {v.shape}")
    if message := controller.step_size_check(dt):
        warnings.warn(message, StepSizeWarning, stacklevel=2)

    t = np.arange(N + 1) * dt
    qd, dqd, ddqd = sample_reference(reference, t)
    stage_t = np.arange(2 * N + 1) * (dt / 2)
    td_all = np.ascontiguousarray(disturbance.evaluate(stage_t))
    if qd.shape != (N + 1, n) or td_all.shape != (2 * N + 1, n):
        raise ShapeError(f"reference and disturbance must have {n} joints, like the controller")

    q = np.empty((N + 1, n))
    dq = np.empty((N + 1, n))
    tau = np.zeros((N + 1, n))
    s = np.zeros((N + 1, n))
    e2 = np.zeros((N + 1, n))
    xi = np.zeros((N + 1, 3))
    q[0], dq[0] = q0, dq0
    state = controller.init_state()
    meta = dict(metadata or {})
    meta.setdefault("label", controller.label)
    meta.update(dt=dt, t_final=N * dt, n_joints=n, status="ok", message="", disturbance_hold=hold)

    def build(k_end: int) -> Result:
        return Result(t[:k_end], q[:k_end], dq[:k_end], qd[:k_end], dqd[:k_end], q[:k_end] - qd[:k_end],
                      tau[:k_end], td_all[: 2 * k_end - 1 : 2], s[:k_end], e2[:k_end], xi[:k_end], meta)

    def fail(k: int, signal: str, i: int, value: float, bound: float, k_end: int):
        reason = "is not finite" if not math.isfinite(value) else f"= {value:.4g} exceeds the bound {bound:g}"
        msg = f"simulation diverged at t = {t[k]:.6g} s (step {k}): {signal}[{i}] {reason}"
        meta.update(status="diverged", message=msg)
        raise DivergenceError(msg, time=float(t[k]), signal=f"{signal}[{i}]", result=build(k_end))

    every = max(N // 50, 1)
    meta["engine"] = "compiled" if use_compiled else "python"
    if use_compiled:
        st = state
        status = np.zeros(4, dtype=np.int64)
        if progress is not None:
            progress(0.0)
        if isinstance(plant, CompiledTwoLinkPlant):
            loop, head, tail = two_link_loop, (), ()
        else:
            loop, head, tail = model_loop, (plant.model.callback, controller.nominal.callback), plant.scratch()
        for k0 in range(0, N + 1, every):
            loop(
                *head, k0, min(k0 + every, N + 1), plant.model.packed, controller.nominal.packed,
                *controller.kernel_args(), st.frac, st.frac_caputo, st.z, st.g_prev, st.xi, st.x0, st.counter,
                st.work, st.M0, st.b0, *tail, qd, dqd, ddqd, td_all, q, dq, tau, s, e2, xi, float(max_abs_state),
                float(max_abs_torque), status,
            )
            if status[0]:
                k, sig_code, i = int(status[1]), int(status[2]), int(status[3])
                name = SIGNAL_NAMES[sig_code]
                arr = {"tau": tau, "s": s, "q": q, "dq": dq}[name][k]
                bound = {"tau": max_abs_torque, "s": math.inf}.get(name, max_abs_state)
                fail(k, name, i, arr[i], bound, k + 1)
            if progress is not None:
                progress(min(k0 + every, N + 1) / (N + 1))
        return build(N + 1)
    step_plant = plant.step
    step_ctrl = controller.step_into
    held = np.empty((3, n))
    if noisy:
        rng = np.random.default_rng(noise_seed)
        noise_q, noise_dq = std_q * rng.standard_normal((N + 1, n)), std_dq * rng.standard_normal((N + 1, n))
        meta.update(noise_q=std_q, noise_dq=std_dq)
    for k in range(N + 1):
        if noisy:
            step_ctrl(state, q[k] + noise_q[k], dq[k] + noise_dq[k], qd[k], dqd[k], ddqd[k], tau[k], s[k], e2[k], xi[k])
        else:
            step_ctrl(state, q[k], dq[k], qd[k], dqd[k], ddqd[k], tau[k], s[k], e2[k], xi[k])
        for name, arr, bound in (("tau", tau[k], max_abs_torque), ("s", s[k], math.inf)):
            if (i := _first_bad(arr, bound)) >= 0:
                fail(k, name, i, arr[i], bound, k + 1)
        if k == N:
            break
        if hold == "step":
            held[:] = td_all[2 * k]
            td_k = held
        else:
            td_k = td_all[2 * k : 2 * k + 3]
        step_plant(q[k], dq[k], tau[k], td_k, dt, q[k + 1], dq[k + 1])
        for name, arr in (("q", q[k + 1]), ("dq", dq[k + 1])):
            if (i := _first_bad(arr, max_abs_state)) >= 0:
                fail(k + 1, name, i, arr[i], max_abs_state, k + 2)
        if progress is not None and k % every == 0:
            progress(k / N)
    if progress is not None:
        progress(1.0)
    return build(N + 1)
