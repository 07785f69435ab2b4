"""Rigid-body models from MJCF through MuJoCo (optional extra ``fosmc[mujoco]``).

M comes from ``mj_fullM`` and the bias C dq + G from ``qfrc_bias`` (MuJoCo's RNE without
acceleration), both after ``mj_fwdPosition`` / ``mj_fwdVelocity`` at the given state. MuJoCo has
no Coriolis matrix; [`MujocoModel.coriolis_matrix`][fosmc.models.mujoco_model.MujocoModel.coriolis_matrix] recovers
the one of Christoffel symbols exactly from the velocity-quadratic part c(v) = bias(q, v) - G(q): the symbols c_ijk
are symmetric in (j, k), so c_ijj = c_i(e_j) and 2 c_ijk = c_i(e_j + e_k) - c_i(e_j) - c_i(e_k), and C_ij = sum_k
c_ijk dq_k. Passive forces (damping, springs) are not part of the bias; the MuJoCo plant applies them.

Only hinge and slide joints are accepted. Gravity is the MJCF's own unless ``gravity`` is given;
contacts are disabled unless ``contacts=True``. A model object owns one ``MjData`` as scratch:
one per thread.

``dynamics = "compiled"`` (the default) gives the model a compiled form, its kinematic tree run
by fosmc's compiled CRBA/RNEA kernel ([`fosmc.models.tree`][fosmc.models.tree]; M with the armature, the bias
without passive forces, as here), so a controller built on it evaluates its nominal model
without Python; ``"engine"``: through MuJoCo from Python. A MuJoCo *plant* is always stepped by
MuJoCo ([`MujocoPlant`][fosmc.plants.mujoco_plant.MujocoPlant]).
"""

from __future__ import annotations

import copy
import functools
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from .base import check_vector, gravity_vector
from .pinocchio_model import check_dynamics
from .locking import resolve
from .uncertainty import Friction, Inertial, Uncertainty

MUJOCO_RANGE = ">=4.0,<5"


def import_mujoco() -> Any:
    try:
        import mujoco
    except ImportError:  # pragma: no cover - depends on the environment
        raise ConfigError("MuJoCo is not installed; install it with: pip install 'fosmc[mujoco]'") from None
    return mujoco


def _quat_to_mat(mujoco, quat) -> np.ndarray:
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat, float))
    return R.reshape(3, 3)


class MujocoModel:
    """A [`RigidBodyModel`][fosmc.models.base.RigidBodyModel] backed by a ``mujoco.MjModel``."""

    def __init__(self, model: Any, *, source: str = "", friction: Friction | None = None, dynamics: str = "compiled",
                 locked: dict[str, float] | None = None):
        mj = import_mujoco()
        self.locked = dict(locked or {})  # the joints frozen out of the file's model, at these positions
        check_dynamics(dynamics)
        self.dynamics = dynamics
        self._mj = mj
        kinds = {int(mj.mjtJoint.mjJNT_HINGE): "revolute", int(mj.mjtJoint.mjJNT_SLIDE): "prismatic"}
        for j in range(model.njnt):
            if int(model.jnt_type[j]) not in kinds:
                name = mj.mj_id2name(model, mj.mjtObj.mjOBJ_JOINT, j) or f"#{j}"
                raise ConfigError(f"{source or 'model'}: joint {name!r} is of type "
                                  f"{mj.mjtJoint(int(model.jnt_type[j])).name}; fosmc supports hinge and slide joints")
        if model.nv == 0:
            raise ConfigError(f"{source or 'model'}: has no joint that moves: fosmc controls joints")
        if model.nq != model.nv or model.njnt != model.nv:
            raise ConfigError(f"{source or 'model'}: needs one coordinate per joint (nq = {model.nq}, nv = {model.nv})")
        self._model = model
        self._data = mj.MjData(model)
        self.source = source
        self.n = int(model.nv)
        self.joint_names = tuple(mj.mj_id2name(model, mj.mjtObj.mjOBJ_JOINT, j) or f"joint{j + 1}" for j in range(self.n))
        self.joint_types = tuple(kinds[int(t)] for t in model.jnt_type)
        self.friction = friction or Friction.none(self.n)

    @functools.cached_property
    def compiled_form(self):
        """The compiled tree's form (``dynamics = "compiled"``), or None: evaluated from Python."""
        return self.tree().compiled_form if self.dynamics == "compiled" else None

    def tree(self):
        """This model as a [`CompiledModel`][fosmc.models.compiled.CompiledModel] of its kinematic tree."""
        from .tree import joints_of_mujoco, tree_model

        return tree_model(joints_of_mujoco(self._model), self.gravity_vector)

    @classmethod
    def from_mjcf(cls, path: str | Path, gravity=None, contacts: bool = False,
                  dynamics: str = "compiled", locked: dict[str, float] | None = None) -> "MujocoModel":
        """The MJCF's model; ``locked`` maps joint names to the position (rad or m) they are
        frozen at: the joint is removed and its body welded to its parent in that pose (with the
        joint's actuators), which is what Pinocchio's reduced model does for a URDF."""
        mj = import_mujoco()
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"plant.model = {str(path)!r}: no such MJCF file")
        positions: dict[str, float] = {}
        try:
            if locked:
                model, positions = _locked(mj, path, locked)
            else:
                model = mj.MjModel.from_xml_path(str(path))
        except ConfigError:
            raise
        except Exception as e:  # MuJoCo raises ValueError with the compiler's message
            raise ConfigError(f"plant.model = {str(path)!r}: MuJoCo could not compile it: {e}") from None
        if gravity is not None:
            model.opt.gravity[:] = gravity_vector(gravity)
        if not contacts:
            model.opt.disableflags |= int(mj.mjtDisableBit.mjDSBL_CONTACT)
        return cls(model, source=str(path), dynamics=dynamics, locked=positions)

    @property
    def mj_model(self) -> Any:
        return self._model

    @property
    def gravity_vector(self) -> np.ndarray:
        return np.array(self._model.opt.gravity)

    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) joint ranges of the MJCF (infinite for a joint without a range)."""
        m = self._model
        limited = np.asarray(m.jnt_limited, bool)
        lo = np.where(limited, m.jnt_range[:, 0], -np.inf)
        hi = np.where(limited, m.jnt_range[:, 1], np.inf)
        return lo.astype(float), hi.astype(float)

    def torque_limits(self) -> np.ndarray:
        """Per-joint symmetric torque limits the MJCF sets (inf where it sets none): the joint's
        actuatorfrcrange and, for each actuator on the joint, its forcerange and its ctrlrange
        times gear and gain, each range [lo, hi] read as |tau| <= min(-lo, hi)."""
        m = self._model
        out = np.full(self.n, np.inf)

        def tighten(dof: int, lo: float, hi: float) -> None:
            out[dof] = min(out[dof], -lo, hi)

        for j in range(m.njnt):
            if m.jnt_actfrclimited[j]:
                tighten(int(m.jnt_dofadr[j]), *m.jnt_actfrcrange[j])
        for a in range(m.nu):
            if int(m.actuator_trntype[a]) != int(self._mj.mjtTrn.mjTRN_JOINT):
                continue
            dof = int(m.jnt_dofadr[int(m.actuator_trnid[a, 0])])
            if m.actuator_forcelimited[a]:
                tighten(dof, *m.actuator_forcerange[a])
            if m.actuator_ctrllimited[a]:
                scale = abs(m.actuator_gear[a, 0] * m.actuator_gainprm[a, 0])
                tighten(dof, *(scale * m.actuator_ctrlrange[a]))
        return out

    # --- uncertainty -------------------------------------------------------------------
    def _link_bodies(self) -> list[int]:
        bodies = [int(b) for b in self._model.jnt_bodyid]
        if len(set(bodies)) != len(bodies):
            raise ConfigError(f"{self.source or 'model'}: a body carries several joints; per-link perturbation "
                              "needs one joint per body")
        return bodies

    def links(self) -> list[Inertial]:
        """Link i = the body that joint i moves, in its body frame (welded children are separate
        MuJoCo bodies and are not included)."""
        m, out = self._model, []
        for b in self._link_bodies():
            R = _quat_to_mat(self._mj, m.body_iquat[b])
            out.append(Inertial(float(m.body_mass[b]), np.array(m.body_ipos[b]), R @ np.diag(m.body_inertia[b]) @ R.T))
        return out

    def with_links(self, links: list[Inertial], friction: Friction | None = None) -> "MujocoModel":
        """A copy with other link inertials; friction goes into dof_damping (viscous) and
        dof_frictionloss (Coulomb, MuJoCo's friction-loss constraint), added to the model's own."""
        mj = self._mj
        m = copy.deepcopy(self._model)
        for b, link in zip(self._link_bodies(), links):
            w, V = np.linalg.eigh(0.5 * (link.inertia + link.inertia.T))
            if np.linalg.det(V) < 0:
                V[:, 0] = -V[:, 0]
            quat = np.empty(4)
            mj.mju_mat2Quat(quat, np.ascontiguousarray(V).ravel())
            m.body_mass[b] = link.mass
            m.body_ipos[b] = link.com
            m.body_inertia[b] = w
            m.body_iquat[b] = quat
            # the compiler's shortcuts for inertial frames that coincide with the body frame are
            # stale now; mark the body general (and not simple) so M is assembled in full
            m.body_sameframe[b] = 0
            m.body_simple[b] = 0
        m.dof_simplenum[:] = 0
        mj.mj_setConst(m, mj.MjData(m))  # refresh derived constants (invweight0, subtree masses)
        f = friction or Friction.none(self.n)
        if any(f.smoothing):
            raise ConfigError("uncertainty.coulomb_smoothing > 0 on a MuJoCo plant: MuJoCo's Coulomb friction is its "
                              "friction-loss constraint (dof_frictionloss), which has no fc tanh(dq / eps) form; use a "
                              "URDF plant (plant.kind = 'pinocchio') or coulomb_smoothing = 0")
        m.dof_damping[:] += np.asarray(f.viscous)
        m.dof_frictionloss[:] += np.asarray(f.coulomb)
        return MujocoModel(m, source=self.source, friction=f, dynamics=self.dynamics, locked=self.locked)

    def frame_positions(self, name: str, q: np.ndarray) -> np.ndarray:
        """The world position of the MJCF body ``name`` at each row of ``q`` (K, n): (K, 3), m
        (``metrics.frame``)."""
        mj, m = self._mj, self._model
        body = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, name)
        if body < 0:
            names = [mj.mj_id2name(m, mj.mjtObj.mjOBJ_BODY, b) for b in range(1, m.nbody)]
            raise ConfigError(f"metrics.frame = {name!r}: {self.source or 'the MJCF'} has no such body; its bodies: "
                              f"{', '.join(b for b in names if b)}")
        d = mj.MjData(m)
        out = np.empty((q.shape[0], 3))
        for k in range(q.shape[0]):
            d.qpos[:] = q[k]
            mj.mj_kinematics(m, d)
            out[k] = d.xpos[body]
        return out

    def perturbed(self, u: Uncertainty) -> "MujocoModel":
        return self.with_links(u.true_links(self.links()), u.friction(self.n))

    # --- dynamics ----------------------------------------------------------------------
    def _at(self, q, dq) -> Any:
        d = self._data
        d.qpos[:] = q
        d.qvel[:] = dq
        self._mj.mj_fwdPosition(self._model, d)
        self._mj.mj_fwdVelocity(self._model, d)
        return d

    def mass_and_bias(self, q, dq, M_out, b_out) -> None:
        d = self._at(q, dq)
        self._mj.mj_fullM(self._model, d, M_out)
        b_out[:] = d.qfrc_bias

    def mass_matrix(self, q) -> np.ndarray:
        M = np.empty((self.n, self.n))
        self.mass_and_bias(check_vector("q", q, self.n), np.zeros(self.n), M, np.empty(self.n))
        return M

    def bias(self, q, dq) -> np.ndarray:
        return np.array(self._at(check_vector("q", q, self.n), check_vector("dq", dq, self.n)).qfrc_bias)

    def gravity(self, q) -> np.ndarray:
        return self.bias(q, np.zeros(self.n))

    def coriolis_matrix(self, q, dq) -> np.ndarray:
        """The Christoffel-symbol C(q, dq), exactly, from n (n + 1) / 2 + 1 bias evaluations."""
        q, dq = check_vector("q", q, self.n), check_vector("dq", dq, self.n)
        n, E = self.n, np.eye(self.n)
        G = self.gravity(q)
        quad = lambda v: self.bias(q, v) - G  # noqa: E731  c(v) = sum_jk c_ijk v_j v_k
        diag = [quad(E[j]) for j in range(n)]
        sym = np.empty((n, n, n))  # sym[i, j, k] = c_ijk
        for j in range(n):
            sym[:, j, j] = diag[j]
            for k in range(j + 1, n):
                sym[:, j, k] = sym[:, k, j] = 0.5 * (quad(E[j] + E[k]) - diag[j] - diag[k])
        return sym @ dq


def _locked(mj, path: Path, locked):
    """(the compiled MJCF with the joints in ``locked`` removed and their bodies posed at the
    given positions, through MjSpec; those positions, defaults filled in: fosmc.models.locking)."""
    spec = mj.MjSpec.from_file(str(path))
    ref = spec.compile()  # the resolved body poses and joint frames
    hinge, slide = mj.mjtJoint.mjJNT_HINGE, mj.mjtJoint.mjJNT_SLIDE
    limits = {}
    for j in range(ref.njnt):
        lo, hi = (float(v) for v in ref.jnt_range[j]) if ref.jnt_limited[j] else (-np.inf, np.inf)
        limits[mj.mj_id2name(ref, mj.mjtObj.mjOBJ_JOINT, j)] = (lo, hi)
    locked = resolve(locked, limits)
    for name, value in locked.items():
        joint = spec.joint(name)
        if joint is None:
            names = [mj.mj_id2name(ref, mj.mjtObj.mjOBJ_JOINT, j) for j in range(ref.njnt)]
            raise ConfigError(f"plant.locked_joints: {path} has no joint {name!r} (its joints: {names})")
        if joint.type not in (hinge, slide):
            raise ConfigError(f"plant.locked_joints: joint {name!r} is a {joint.type.name}; only hinge and slide "
                              "joints can be locked at one position")
        j = mj.mj_name2id(ref, mj.mjtObj.mjOBJ_JOINT, name)
        b = int(ref.jnt_bodyid[j])
        if int(ref.body_jntnum[b]) != 1:
            raise ConfigError(f"plant.locked_joints: joint {name!r} shares its body with other joints")
        R = _quat_to_mat(mj, ref.body_quat[b])
        axis, anchor, value = np.array(ref.jnt_axis[j]), np.array(ref.jnt_pos[j]), float(value) - float(ref.qpos0[ref.jnt_qposadr[j]])
        body = joint.parent
        if joint.type == hinge:  # turn the body about the joint's axis through its anchor
            turn = np.empty(4)
            mj.mju_axisAngle2Quat(turn, axis, value)
            quat = np.empty(4)
            mj.mju_mulQuat(quat, np.array(ref.body_quat[b]), turn)
            body.pos = ref.body_pos[b] + R @ (anchor - _quat_to_mat(mj, turn) @ anchor)
            body.alt.type = mj.mjtOrientation.mjORIENTATION_QUAT
            body.quat = quat
        else:
            body.pos = ref.body_pos[b] + R @ axis * value
        for actuator in list(spec.actuators):
            if actuator.target == name:
                spec.delete(actuator)
        spec.delete(joint)
    if len(locked) >= ref.njnt:
        raise ConfigError("plant.locked_joints locks every joint of the model; at least one must move")
    return spec.compile(), locked
