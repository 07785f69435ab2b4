"""Any kinematic tree of revolute and prismatic joints as a compiled model: the tree read from a
Pinocchio model (URDF) or a MuJoCo model (MJCF), packed into one parameter vector, and the
compiled kernel of [`fosmc.models.tree_kernels`][fosmc.models.tree_kernels] (CRBA for M, RNEA for the bias) as its
``mass_bias``. The result is a [`CompiledModel`][fosmc.models.compiled.CompiledModel], so the compiled
loop, the compiled RK4 plant and [`RealTimeController`][fosmc.realtime.RealTimeController] run it without
Python in the loop.

Conventions (Pinocchio's): joint k moves body k; its frame sits at ``rotation``, ``translation``
in the frame of its parent joint (``parent`` = -1: the world) and turns about, or slides along,
``axis`` (unit, in its own frame). Body k's inertia (mass, centre of mass ``com`` and rotational
inertia about the centre of mass, in joint k's frame) includes whatever is welded to it.
Parents come before children. ``armature`` (MuJoCo's rotor inertia) adds to M's diagonal;
``viscous`` and ``coulomb`` friction add to the bias, as in the Pinocchio model.

This module imports no numba: the layout constants are read by the kernel module.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from .uncertainty import Friction

# packed layout: [n, gx, gy, gz], then STRIDE values per joint
HEAD = 4
PARENT, KIND, ROT, POS, AXIS, MASS, FIRST, INERTIA, VISCOUS, COULOMB, ARMATURE, SMOOTHING = (
    0, 1, 2, 11, 14, 17, 18, 21, 30, 31, 32, 33)
STRIDE = 34
REVOLUTE, PRISMATIC = 0.0, 1.0
MAX_JOINTS = 64  # the kernel's working memory is sized for this many joints


@dataclass(frozen=True)
class TreeJoint:
    """One joint and the body it moves (module docstring)."""

    name: str
    parent: int
    kind: str  # "revolute" or "prismatic"
    rotation: np.ndarray  # (3, 3)
    translation: np.ndarray  # (3,)
    axis: np.ndarray  # (3,)
    mass: float
    com: np.ndarray  # (3,)
    inertia: np.ndarray  # (3, 3) about the centre of mass
    armature: float = 0.0


def pack(joints: list[TreeJoint], gravity, friction: Friction | None = None) -> np.ndarray:
    """The parameter vector of the tree kernel."""
    n = len(joints)
    if not 1 <= n <= MAX_JOINTS:
        raise ConfigError(f"a compiled tree has 1 to {MAX_JOINTS} joints, this one has {n}")
    friction = friction or Friction.none(n)
    p = np.zeros(HEAD + n * STRIDE)
    p[0] = n
    p[1:4] = np.asarray(gravity, float)
    for k, j in enumerate(joints):
        if not -1 <= j.parent < k:
            raise ConfigError(f"joint {j.name!r}: its parent ({j.parent}) must come before it")
        if j.kind not in ("revolute", "prismatic"):
            raise ConfigError(f"joint {j.name!r} is {j.kind}; a compiled tree has revolute and prismatic joints")
        axis = np.asarray(j.axis, float)
        o = HEAD + k * STRIDE
        c = np.asarray(j.com, float)
        cx = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
        p[o + PARENT] = j.parent
        p[o + KIND] = PRISMATIC if j.kind == "prismatic" else REVOLUTE
        p[o + ROT : o + ROT + 9] = np.asarray(j.rotation, float).ravel()
        p[o + POS : o + POS + 3] = j.translation
        p[o + AXIS : o + AXIS + 3] = axis / np.linalg.norm(axis)
        p[o + MASS] = j.mass
        p[o + FIRST : o + FIRST + 3] = j.mass * c
        p[o + INERTIA : o + INERTIA + 9] = (np.asarray(j.inertia, float) - j.mass * cx @ cx).ravel()  # about the origin
        p[o + VISCOUS] = friction.viscous[k]
        p[o + COULOMB] = friction.coulomb[k]
        p[o + SMOOTHING] = friction.smoothing_of(n)[k]  # eps of coulomb tanh(dq / eps); 0: sign
        p[o + ARMATURE] = j.armature
    return p


def tree_model(joints: list[TreeJoint], gravity, friction: Friction | None = None):
    """A [`CompiledModel`][fosmc.models.compiled.CompiledModel] of the tree."""
    from .compiled import CompiledModel
    from .tree_kernels import tree_coriolis, tree_mass_bias

    return CompiledModel(tree_mass_bias, pack(joints, gravity, friction), len(joints),
                         tuple(j.name for j in joints), coriolis=tree_coriolis)


_PIN_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def joints_of_pinocchio(model) -> list[TreeJoint]:
    """The tree of a ``pinocchio.Model`` whose joints each have one coordinate."""
    out = []
    for k in range(1, model.njoints):
        jm = model.joints[k]
        short = jm.shortname()
        kind = "prismatic" if short.startswith("JointModelP") else "revolute"  # continuous: the angle
        axis = np.array(jm.extract().axis if "Unaligned" in short else _PIN_AXES[short[-1]], float)
        M, inertia = model.jointPlacements[k], model.inertias[k]
        out.append(TreeJoint(str(model.names[k]), int(model.parents[k]) - 1, kind, np.array(M.rotation),
                             np.array(M.translation), axis, float(inertia.mass), np.array(inertia.lever),
                             np.array(inertia.inertia)))
    return out


def joints_of_mujoco(model) -> list[TreeJoint]:
    """The tree of a ``mujoco.MjModel`` with one hinge or slide joint per moving body (bodies
    without a joint are welded to their parent: their inertia is folded into it)."""
    import mujoco

    def rot(quat):
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, np.asarray(quat, float))
        return R.reshape(3, 3)

    joint_of_body = {}
    for j in range(model.njnt):
        b = int(model.jnt_bodyid[j])
        if b in joint_of_body:
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"#{b}"
            raise ConfigError(f"body {name!r} carries several joints; a compiled tree needs one joint per body")
        joint_of_body[b] = j
    if np.any(np.asarray(model.qpos0) != 0.0):
        raise ConfigError("a joint has a nonzero reference position (MJCF ref); a compiled tree needs qpos0 = 0")
    # frame[b] = (R, pos, anc): body b's frame in the body frame of anc, its nearest ancestor
    # that has a joint (0: the world); parts[b]: the inertias that move with joint body b
    frame: dict[int, tuple] = {}
    parts: dict[int, list] = {}
    for b in range(1, model.nbody):
        pb = int(model.body_parentid[b])
        R0, p0, anc = (np.eye(3), np.zeros(3), pb) if pb == 0 or pb in joint_of_body else frame[pb]
        frame[b] = (R0 @ rot(model.body_quat[b]), R0 @ model.body_pos[b] + p0, anc)
        owner = b if b in joint_of_body else anc
        if owner == 0:
            continue  # welded to the world
        R, pos = (np.eye(3), np.zeros(3)) if owner == b else frame[b][:2]
        Ri = R @ rot(model.body_iquat[b])
        parts.setdefault(owner, []).append((float(model.body_mass[b]), R @ model.body_ipos[b] + pos,
                                            Ri @ np.diag(model.body_inertia[b]) @ Ri.T))
    order = sorted(joint_of_body, key=lambda b: joint_of_body[b])
    index = {b: k for k, b in enumerate(order)}
    kinds = {int(mujoco.mjtJoint.mjJNT_HINGE): "revolute", int(mujoco.mjtJoint.mjJNT_SLIDE): "prismatic"}
    out = []
    for b in order:
        j = joint_of_body[b]
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j + 1}"
        if int(model.jnt_type[j]) not in kinds:
            raise ConfigError(f"joint {name!r}: a compiled tree has hinge and slide joints")
        # joint frame = body frame moved to the joint's anchor (same axes)
        R, pos, anc = frame[b]
        anchor = np.array(model.jnt_pos[j], float)
        parent_anchor = np.array(model.jnt_pos[joint_of_body[anc]], float) if anc > 0 else np.zeros(3)
        masses = parts.get(b, [])
        mass = sum(m for m, _, _ in masses)
        com = sum(m * c for m, c, _ in masses) / mass if mass > 0 else np.zeros(3)
        inertia = np.zeros((3, 3))
        for m, c, I in masses:  # parallel axes to the joint body's centre of mass
            d = c - com
            inertia += I + m * (d @ d * np.eye(3) - np.outer(d, d))
        out.append(TreeJoint(name, index[anc] if anc > 0 else -1, kinds[int(model.jnt_type[j])], R,
                             R @ anchor + pos - parent_anchor, np.array(model.jnt_axis[j], float), mass, com - anchor,
                             inertia, float(model.dof_armature[int(model.jnt_dofadr[j])])))
    if len(out) != model.nv:
        raise ConfigError(f"the model has {model.nv} degrees of freedom and {len(out)} joints of one coordinate")
    return out


def forward_kinematics(p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World positions (n, 3) and rotations (n, 3, 3) of the joint frames of the tree packed in
    ``p`` at joint positions ``q`` (numpy; for drawing and checks, not for the loop)."""
    n = int(p[0])
    pos, rot = np.zeros((n, 3)), np.zeros((n, 3, 3))
    for k in range(n):
        o = HEAD + k * STRIDE
        R = p[o + ROT : o + ROT + 9].reshape(3, 3)
        t = p[o + POS : o + POS + 3].copy()
        a = p[o + AXIS : o + AXIS + 3]
        if p[o + KIND] == PRISMATIC:
            t = t + R @ a * q[k]
        else:
            c, s = np.cos(q[k]), np.sin(q[k])
            ax = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
            R = R @ (c * np.eye(3) + s * ax + (1 - c) * np.outer(a, a))
        par = int(p[o + PARENT])
        if par < 0:
            pos[k], rot[k] = t, R
        else:
            pos[k], rot[k] = pos[par] + rot[par] @ t, rot[par] @ R
    return pos, rot


def link_tips(p: np.ndarray, pos: np.ndarray, rot: np.ndarray) -> dict[int, np.ndarray]:
    """For each leaf body (no child joint), the point twice as far from its joint as its centre
    of mass: where a uniform link would end, the drawn end of the stick figure."""
    n = int(p[0])
    parents = {int(p[HEAD + k * STRIDE + PARENT]) for k in range(n)}
    out = {}
    for k in range(n):
        o = HEAD + k * STRIDE
        if k in parents or p[o + MASS] <= 0:
            continue
        com = p[o + FIRST : o + FIRST + 3] / p[o + MASS]
        out[k] = pos[k] + rot[k] @ (2.0 * com)
    return out
