"""Rigid-body models from URDF through Pinocchio (optional extra ``fosmc[pinocchio]``).

M comes from ``crba``, the Coriolis matrix from ``computeCoriolisMatrix``, G from
``computeGeneralizedGravity`` and the bias C dq + G from ``nonLinearEffects``; forward dynamics
(for the plant) from ``aba``. Fixed joints are merged by Pinocchio's URDF parser; revolute,
prismatic and continuous joints are supported, anything else (floating, planar, spherical) is
rejected by name; a ``<mimic>`` pair is frozen (`fosmc.models.locking`).

A ``continuous`` joint is an unbounded revolute joint, which Pinocchio represents by two
coordinates (cos, sin) for its one velocity. fosmc uses the joint angle as the coordinate
everywhere (configs, references, ``model inspect --q``, results):
[`PinocchioModel.configuration`][fosmc.models.pinocchio_model.PinocchioModel.configuration]
maps angles to Pinocchio's configuration vector and
[`PinocchioModel.angles`][fosmc.models.pinocchio_model.PinocchioModel.angles] back; every
Pinocchio call goes through the first.

``locked`` joints (``plant.locked_joints``) are frozen at a given position with Pinocchio's
``buildReducedModel``: the model then has the remaining joints only, the locked bodies welded to
their parents in the locked pose.

A URDF does not say where gravity points: ``gravity`` (m/s^2, world frame) defaults to
Pinocchio's (0, 0, -9.81).

A model object owns one Pinocchio ``Data`` as scratch, so it must not be shared between
threads; build one per run (``fosmc.build.build_scenario`` does).

``dynamics = "compiled"`` (the default) gives the model a compiled form: the same tree run by
fosmc's compiled CRBA/RNEA kernel ([`fosmc.models.tree`][fosmc.models.tree], equal to Pinocchio's to rounding),
so runs on it use the compiled loop and the compiled RK4 plant. ``"engine"``: every evaluation
goes through Pinocchio from Python (the Python-driven engine).
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError, OptionError
from .base import check_vector, gravity_vector
from .locking import Mimic, resolve
from .uncertainty import Friction, Inertial, Uncertainty

SUPPORTED_JOINTS = {
    "JointModelRX": "revolute", "JointModelRY": "revolute", "JointModelRZ": "revolute",
    "JointModelRevoluteUnaligned": "revolute",
    "JointModelRUBX": "continuous", "JointModelRUBY": "continuous", "JointModelRUBZ": "continuous",
    "JointModelRevoluteUnboundedUnaligned": "continuous",
    "JointModelPX": "prismatic", "JointModelPY": "prismatic", "JointModelPZ": "prismatic",
    "JointModelPrismaticUnaligned": "prismatic",
}


DYNAMICS = ("compiled", "engine")


def check_dynamics(dynamics: str) -> None:
    if dynamics not in DYNAMICS:
        raise OptionError("plant.dynamics", dynamics, f"one of {list(DYNAMICS)}")


def import_pinocchio() -> Any:
    try:
        import pinocchio
    except ImportError:  # pragma: no cover - depends on the environment
        raise ConfigError("Pinocchio is not installed; install it with: pip install 'fosmc[pinocchio]'") from None
    return pinocchio


class PinocchioModel:
    """A [`RigidBodyModel`][fosmc.models.base.RigidBodyModel] backed by a ``pinocchio.Model``."""

    def __init__(self, model: Any, *, source: str = "", friction: Friction | None = None, dynamics: str = "compiled",
                 locked: dict[str, float] | None = None):
        pin = import_pinocchio()
        check_dynamics(dynamics)
        self.dynamics = dynamics
        self._pin = pin
        bad = [(name, j.shortname()) for name, j in zip(model.names[1:], model.joints[1:])
               if j.shortname() not in SUPPORTED_JOINTS]
        if bad:
            name, kind = bad[0]
            raise ConfigError(
                f"{source or 'model'}: joint {name!r} is of type {kind}; fosmc supports revolute, continuous and "
                f"prismatic joints (a floating base, planar or spherical joint is not supported: fix it in the file, "
                f"or lock it with plant.locked_joints if it is a 1-DOF joint)"
            )
        if model.nv == 0:
            raise ConfigError(f"{source or 'model'}: has no joint that moves (a fixed-base model of fixed joints only, "
                              "or every joint locked): fosmc controls joints")
        self._model = model
        # where each joint's coordinates sit in Pinocchio's configuration vector
        self._idx_q = np.array([j.idx_q for j in model.joints[1:]], dtype=int)
        self._unbounded = np.array([j.nq == 2 for j in model.joints[1:]], dtype=bool)
        self._data = model.createData()
        self.source = source
        self.locked = dict(locked or {})  # the joints frozen out of the file's model, at these positions
        self.n = int(model.nv)
        self.joint_names = tuple(str(s) for s in model.names[1:])
        self.joint_types = tuple(SUPPORTED_JOINTS[j.shortname()] for j in model.joints[1:])
        self.friction = friction or Friction.none(self.n)
        iu = np.triu_indices(self.n, 1)
        self._upper, self._lower = iu, (iu[1], iu[0])

    @functools.cached_property
    def compiled_form(self):
        """The compiled tree's form (``dynamics = "compiled"``), or None: evaluated from Python."""
        return self.tree().compiled_form if self.dynamics == "compiled" else None

    def tree(self):
        """This model as a [`CompiledModel`][fosmc.models.compiled.CompiledModel] of its kinematic tree."""
        from .tree import joints_of_pinocchio, tree_model

        return tree_model(joints_of_pinocchio(self._model), self.gravity_vector, self.friction)

    @classmethod
    def from_urdf(cls, path: str | Path, gravity=None, dynamics: str = "compiled",
                  locked: dict[str, float] | None = None) -> "PinocchioModel":
        """The URDF's model; ``locked`` maps joint names to the position (rad or m) they are
        frozen at."""
        pin = import_pinocchio()
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"plant.model = {str(path)!r}: no such URDF file")
        try:
            model = pin.buildModelFromUrdf(str(path))  # a <mimic> joint comes out as a joint of its own
        except Exception as e:  # Pinocchio raises ValueError/RuntimeError with the parser's message
            raise ConfigError(f"plant.model = {str(path)!r}: Pinocchio could not read it: {e}") from None
        try:
            names = set(model.names)  # a <mimic> joint the parser did not keep (a fixed one) couples nothing
            mimics = [m for m in _mimic_joints(path) if m.joint in names and m.leader in names]
            positions = resolve(locked, _limits(model), mimics)
        except ConfigError as e:
            raise ConfigError(f"plant.model = {str(path)!r}: {e}") from None
        if positions:
            model = _reduced(pin, model, positions, str(path))
        if gravity is not None:
            model.gravity.linear = gravity_vector(gravity)
        return cls(model, source=str(path), dynamics=dynamics, locked=positions)

    def configuration(self, q) -> np.ndarray:
        """Pinocchio's configuration vector for the joint positions ``q`` (angles for
        continuous joints, which Pinocchio stores as (cos, sin))."""
        if not self._unbounded.any():
            return q
        out = np.empty(self._model.nq)
        bounded = ~self._unbounded
        out[self._idx_q[bounded]] = q[bounded]
        out[self._idx_q[self._unbounded]] = np.cos(q[self._unbounded])
        out[self._idx_q[self._unbounded] + 1] = np.sin(q[self._unbounded])
        return out

    def angles(self, config) -> np.ndarray:
        """The joint positions of a Pinocchio configuration vector (inverse of `configuration`)."""
        config = np.asarray(config, float)
        out = config[self._idx_q].copy()
        i = self._idx_q[self._unbounded]
        out[self._unbounded] = np.arctan2(config[i + 1], config[i])
        return out

    @property
    def pin_model(self) -> Any:
        return self._model

    def frame_positions(self, name: str, q: np.ndarray) -> np.ndarray:
        """The world position of the URDF link or joint frame ``name`` at each row of ``q`` (K, n):
        (K, 3), m (``metrics.frame``)."""
        pin, m = self._pin, self._model
        frames = [f.name for f in m.frames]
        if name not in frames or name == "universe":
            links = sorted({f.name for f in m.frames if f.type == pin.FrameType.BODY})
            raise ConfigError(f"metrics.frame = {name!r}: {self.source or 'the URDF'} has no such frame; its links: "
                              f"{', '.join(links)}")
        fid, data = m.getFrameId(name), m.createData()
        out = np.empty((q.shape[0], 3))
        for k in range(q.shape[0]):
            pin.framesForwardKinematics(m, data, self.configuration(q[k]))
            out[k] = data.oMf[fid].translation
        return out

    @property
    def gravity_vector(self) -> np.ndarray:
        return np.array(self._model.gravity.linear)

    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) joint position limits from the URDF (infinite where it gives none, and
        for continuous joints; a revolute joint without a <limit> reads as [0, 0] in Pinocchio,
        which is taken as none)."""
        lo = np.array(self._model.lowerPositionLimit, float)[self._idx_q]
        hi = np.array(self._model.upperPositionLimit, float)[self._idx_q]
        none = self._unbounded | (lo == hi)
        return np.where(none, -np.inf, lo), np.where(none, np.inf, hi)

    def velocity_limits(self) -> np.ndarray:
        """Per-joint velocity limits from the URDF's <limit velocity> (inf where it gives none or 0)."""
        v = np.array(self._model.velocityLimit, float)
        return np.where((v > 0) & np.isfinite(v) & (v < 1e300), v, np.inf)

    def torque_limits(self) -> np.ndarray:
        """Per-joint torque limits from the URDF's <limit effort> (inf where it gives none or 0)."""
        e = np.array(self._model.effortLimit, float)
        return np.where((e > 0) & np.isfinite(e) & (e < 1e300), e, np.inf)

    # --- uncertainty -------------------------------------------------------------------
    def links(self) -> list[Inertial]:
        """Link i = the body that joint i moves (with its fixed children merged), in joint i's frame."""
        return [Inertial(float(I.mass), np.array(I.lever), np.array(I.inertia)) for I in self._model.inertias[1:]]

    def with_links(self, links: list[Inertial], friction: Friction | None = None) -> "PinocchioModel":
        model = self._pin.Model(self._model)
        for j, b in enumerate(links, start=1):
            model.inertias[j] = self._pin.Inertia(float(b.mass), np.asarray(b.com, float), np.asarray(b.inertia, float))
        return PinocchioModel(model, source=self.source, friction=friction or self.friction, dynamics=self.dynamics,
                              locked=self.locked)

    def perturbed(self, u: Uncertainty) -> "PinocchioModel":
        """The true model for ``u``: links perturbed, its friction added to the model's own."""
        return self.with_links(u.true_links(self.links()), self.friction.plus(u.friction(self.n)))

    def file_friction(self) -> Friction:
        """The URDF's ``<dynamics damping friction>`` of each joint, as viscous and Coulomb friction."""
        return Friction(tuple(float(v) for v in self._model.damping), tuple(float(v) for v in self._model.friction))

    def with_friction(self, friction: Friction) -> "PinocchioModel":
        """The same model with this joint friction in its bias (a controller's nominal friction)."""
        return PinocchioModel(self._model, source=self.source, friction=friction, dynamics=self.dynamics,
                              locked=self.locked)

    # --- dynamics ----------------------------------------------------------------------
    def _friction(self, dq: np.ndarray) -> np.ndarray | float:
        return self.friction.torque(dq) if self.friction.active else 0.0

    def mass_and_bias(self, q, dq, M_out, b_out) -> None:
        """M and b = C dq + G (+ the plant's friction) into caller arrays."""
        pin, m, d = self._pin, self._model, self._data
        q = self.configuration(q)
        M_out[:] = pin.crba(m, d, q)
        M_out[self._lower] = M_out[self._upper]  # some Pinocchio versions fill only the upper triangle
        b_out[:] = pin.nonLinearEffects(m, d, q, dq) + self._friction(dq)

    def mass_matrix(self, q) -> np.ndarray:
        M = self._pin.crba(self._model, self._data, self.configuration(check_vector("q", q, self.n))).copy()
        M[self._lower] = M[self._upper]
        return M

    def coriolis_matrix(self, q, dq) -> np.ndarray:
        q, dq = check_vector("q", q, self.n), check_vector("dq", dq, self.n)
        return self._pin.computeCoriolisMatrix(self._model, self._data, self.configuration(q), dq).copy()

    def gravity(self, q) -> np.ndarray:
        return self._pin.computeGeneralizedGravity(self._model, self._data,
                                                   self.configuration(check_vector("q", q, self.n))).copy()

    def bias(self, q, dq) -> np.ndarray:
        q, dq = check_vector("q", q, self.n), check_vector("dq", dq, self.n)
        return self._pin.nonLinearEffects(self._model, self._data, self.configuration(q), dq).copy() + self._friction(dq)

    def forward_dynamics(self, q, dq, tau) -> np.ndarray:
        """qdd = M^-1 (tau - C dq - G - friction), by the articulated-body algorithm."""
        return self._pin.aba(self._model, self._data, self.configuration(q), dq, tau - self._friction(dq)).copy()


def _reduced(pin, model, locked: dict[str, float], source: str):
    """``model`` with the joints named in ``locked`` frozen at those positions."""
    ids, names = [], list(model.names)
    q_ref = pin.neutral(model)
    for name, value in locked.items():
        if name not in names[1:]:
            raise ConfigError(f"plant.locked_joints: {source} has no joint {name!r} (its joints: {names[1:]})")
        j = names.index(name)
        jm = model.joints[j]
        if jm.nv != 1:
            raise ConfigError(f"plant.locked_joints: joint {name!r} has {jm.nv} degrees of freedom; only 1-DOF joints "
                              "can be locked at one position")
        if jm.nq == 2:  # continuous: (cos, sin)
            q_ref[jm.idx_q], q_ref[jm.idx_q + 1] = np.cos(value), np.sin(value)
        else:
            q_ref[jm.idx_q] = value
        ids.append(j)
    if len(ids) == model.njoints - 1:
        raise ConfigError("plant.locked_joints locks every joint of the model; at least one must move")
    return pin.buildReducedModel(model, ids, q_ref)


def _limits(model) -> dict[str, tuple[float, float]]:
    """Each 1-DOF joint's position limits (-inf, inf for a continuous joint)."""
    out = {}
    for j in range(1, model.njoints):
        jm = model.joints[j]
        if jm.nv == 1:
            lo, hi = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
            out[model.names[j]] = (-np.inf, np.inf) if jm.nq == 2 or lo == hi else (float(lo), float(hi))
    return out


def _mimic_joints(path: Path) -> list[Mimic]:
    """The URDF's <mimic> joints (Pinocchio's parser makes each a joint of its own)."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except ET.ParseError:
        return []  # Pinocchio's parser reports the file's error
    out = []
    for j in root.iter("joint"):
        tag = j.find("mimic")
        if tag is not None:
            out.append(Mimic(j.get("name", "?"), tag.get("joint", "?"), float(tag.get("multiplier", 1.0)),
                             float(tag.get("offset", 0.0))))
    return out
