"""MuJoCo as the plant: the MJCF model stepped by MuJoCo's own RK4 at the control step.

Each step writes (q, dq) and the torque into a private ``MjData`` and calls ``mj_step`` once with
``integrator = RK4`` and ``timestep = plant_dt`` (both forced, whatever the MJCF says). The torque
enters through the model's motor actuators, which must be one per joint, with a fixed gain and
any gear (the control written is tau / (gear gain), so the joint gets tau: a geared motor with
its ctrlrange in motor units works as written by the vendor), no bias (a position or velocity
servo is not a torque source) and no activation dynamics; their ctrlrange/forcerange (and the
joints' actuatorfrcrange)
must contain the run's torque box (``actuator.torque_limit = "model"`` reads them), so that
MuJoCo never clamps a torque fosmc logged as applied; a model without actuators gets the torque as
``qfrc_applied``. The disturbance is applied as ``qfrc_applied`` too and, unlike the closed-form
plants, is held over the step (MuJoCo evaluates no user forces at RK4 stages): runs on this plant
use ``disturbance_hold = "step"``. Damping, armature, springs and friction loss act as the MJCF
(and the plant's friction, see [`fosmc.models.uncertainty`][fosmc.models.uncertainty]) say.
"""

from __future__ import annotations

import copy

import numpy as np

from ..errors import ConfigError
from ..models.mujoco_model import MujocoModel


class MujocoPlant:
    """Steps a [`MujocoModel`][fosmc.models.mujoco_model.MujocoModel] (its own copy, so the caller's model is not
    changed)."""

    compiled_form = None  # stepped from Python
    disturbance_holds = ("step",)  # MuJoCo evaluates no user force at its RK4 stages

    def __init__(self, model: MujocoModel, plant_dt: float):
        mj = model._mj
        self._mj = mj
        self.model = model
        m = copy.deepcopy(model.mj_model)
        m.opt.integrator = int(mj.mjtIntegrator.mjINT_RK4)
        m.opt.timestep = float(plant_dt)
        self._m = m
        self._d = mj.MjData(m)
        self.plant_dt = float(plant_dt)
        self.n = model.n
        self._perm = self._actuator_order(m, model.source)
        # joint torque per unit of control: MuJoCo applies gear * (gain * ctrl)
        self._per_ctrl = None if self._perm is None else m.actuator_gear[self._perm, 0] * m.actuator_gainprm[self._perm, 0]

    def _actuator_order(self, m, source: str) -> np.ndarray | None:
        """ctrl index of each joint's motor, or None when torques go to qfrc_applied."""
        mj, n = self._mj, self.n
        if m.nu == 0:
            return None
        where = f"{source or 'MJCF'}: actuator"
        if m.nu != n:
            raise ConfigError(f"{where}s: need one motor per joint ({n}) or none, found {m.nu}")
        perm = np.full(n, -1)
        for a in range(m.nu):
            name = mj.mj_id2name(m, mj.mjtObj.mjOBJ_ACTUATOR, a) or f"#{a}"
            checks = (
                (int(m.actuator_trntype[a]) == int(mj.mjtTrn.mjTRN_JOINT), "must act on a joint"),
                (m.actuator_gear[a, 0] != 0.0 and not np.any(m.actuator_gear[a, 1:]), "needs a nonzero gear on its joint"),
                (int(m.actuator_gaintype[a]) == int(mj.mjtGain.mjGAIN_FIXED) and m.actuator_gainprm[a, 0] != 0.0
                 and not np.any(m.actuator_gainprm[a, 1:3]), "must have a fixed nonzero gain (a motor)"),
                (int(m.actuator_biastype[a]) == int(mj.mjtBias.mjBIAS_NONE),
                 "has a bias: it is a position or velocity servo, not a torque source (fosmc commands joint torques; "
                 "make it a <motor>, or remove it to get the torque as qfrc_applied)"),
                (int(m.actuator_dyntype[a]) == int(mj.mjtDyn.mjDYN_NONE), "must have no activation dynamics"),
            )
            for ok, why in checks:
                if not ok:
                    raise ConfigError(f"{where} {name!r} {why}")
            j = int(m.actuator_trnid[a, 0])
            if perm[int(m.jnt_dofadr[j])] >= 0:
                raise ConfigError(f"{where} {name!r}: a second motor on the same joint")
            perm[int(m.jnt_dofadr[j])] = a
        return perm

    def check_torque_box(self, limits: np.ndarray) -> None:
        """MuJoCo clamps a torque outside the MJCF's ranges itself, which would make the logged
        tau differ from the applied one: the run's box (``actuator.torque_limit``) must lie
        inside them (``"model"`` does)."""
        own = self.model.torque_limits()
        over = [i for i in range(self.n) if limits[i] > own[i] * (1 + 1e-12)]
        if over:
            names = [self.model.joint_names[i] if i < len(self.model.joint_names) else str(i) for i in over]
            raise ConfigError(f"{self.model.source or 'the MJCF'} limits the torque of joint(s) {names} to "
                              f"{[float(own[i]) for i in over]} N m (ctrlrange/forcerange/actuatorfrcrange) and MuJoCo "
                              "would clamp it unlogged: set actuator.torque_limit = 'model' or a box inside those limits")

    def step(self, q, dq, tau, td, h, q_out, dq_out) -> None:
        """One MuJoCo RK4 step of length h (= plant_dt) from (q, dq) with tau and td[0] held."""
        if h != self.plant_dt:
            raise ValueError(f"MujocoPlant was built for plant_dt = {self.plant_dt}, asked to step {h}")
        d = self._d
        d.qpos[:] = q
        d.qvel[:] = dq
        if self._perm is None:
            d.qfrc_applied[:] = tau + td[0]
        else:
            d.ctrl[self._perm] = tau / self._per_ctrl
            d.qfrc_applied[:] = td[0]
        self._mj.mj_step(self._m, d)
        q_out[:] = d.qpos
        dq_out[:] = d.qvel
