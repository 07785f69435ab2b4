"""Rigid-body models from URDF through Pinocchio (optional extra ``fosmc[pinocchio]``).

M comes from ``crba``, the Coriolis matrix from ``computeCoriolisMatrix``, G from
``computeGeneralizedGravity`` and the bias C dq + G from ``nonLinearEffects``; forward dynamics
(for the plant) from ``aba``. Fixed joints are merged by Pinocchio's URDF parser; revolute and
prismatic joints (one coordinate each) are supported, anything else is rejected by name.

A URDF does not say where gravity points: ``gravity`` (m/s^2, world frame) defaults to
Pinocchio's (0, 0, -9.81).

A model object owns one Pinocchio ``Data`` as scratch, so it must not be shared between
threads; build one per run (``fosmc.build.build_scenario`` does).

``dynamics = "compiled"`` (the default) gives the model a compiled form: the same tree run by
fosmc's compiled CRBA/RNEA kernel (:mod:`fosmc.models.tree`, equal to Pinocchio's to rounding),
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
from .uncertainty import Friction, Inertial, Uncertainty

SUPPORTED_JOINTS = {
    "JointModelRX": "revolute", "JointModelRY": "revolute", "JointModelRZ": "revolute",
    "JointModelRevoluteUnaligned": "revolute",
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
    """A :class:`~fosmc.models.base.RigidBodyModel` backed by a ``pinocchio.Model``."""

    def __init__(self, model: Any, *, source: str = "", friction: Friction | None = None, dynamics: str = "compiled"):
        pin = import_pinocchio()
        check_dynamics(dynamics)
        self.dynamics = dynamics
        self._pin = pin
        bad = [(name, j.shortname()) for name, j in zip(model.names[1:], model.joints[1:])
               if j.shortname() not in SUPPORTED_JOINTS]
        if bad:
            name, kind = bad[0]
            raise ConfigError(
                f"{source or 'model'}: joint {name!r} is of type {kind}; fosmc supports revolute and prismatic "
                f"joints with one coordinate each (a 'continuous' URDF joint is unbounded in Pinocchio: "
                f"make it 'revolute' with limits)"
            )
        if model.nq != model.nv:
            raise ConfigError(f"{source or 'model'}: nq = {model.nq} differs from nv = {model.nv}")
        self._model = model
        self._data = model.createData()
        self.source = source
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
        """This model as a :class:`~fosmc.models.compiled.CompiledModel` of its kinematic tree."""
        from .tree import joints_of_pinocchio, tree_model

        return tree_model(joints_of_pinocchio(self._model), self.gravity_vector, self.friction)

    @classmethod
    def from_urdf(cls, path: str | Path, gravity=None, dynamics: str = "compiled") -> "PinocchioModel":
        pin = import_pinocchio()
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"plant.model = {str(path)!r}: no such URDF file")
        try:
            model = pin.buildModelFromUrdf(str(path))
        except Exception as e:  # Pinocchio raises ValueError/RuntimeError with the parser's message
            raise ConfigError(f"plant.model = {str(path)!r}: Pinocchio could not read it: {e}") from None
        if gravity is not None:
            model.gravity.linear = gravity_vector(gravity)
        return cls(model, source=str(path), dynamics=dynamics)

    @property
    def pin_model(self) -> Any:
        return self._model

    @property
    def gravity_vector(self) -> np.ndarray:
        return np.array(self._model.gravity.linear)

    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) joint position limits from the URDF (infinite where it gives none)."""
        return np.array(self._model.lowerPositionLimit, float), np.array(self._model.upperPositionLimit, float)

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
        return PinocchioModel(model, source=self.source, friction=friction or self.friction, dynamics=self.dynamics)

    def perturbed(self, u: Uncertainty) -> "PinocchioModel":
        return self.with_links(u.true_links(self.links()), u.friction(self.n))

    # --- dynamics ----------------------------------------------------------------------
    def _friction(self, dq: np.ndarray) -> np.ndarray | float:
        return self.friction.torque(dq) if self.friction.active else 0.0

    def mass_and_bias(self, q, dq, M_out, b_out) -> None:
        """M and b = C dq + G (+ the plant's friction) into caller arrays."""
        pin, m, d = self._pin, self._model, self._data
        M_out[:] = pin.crba(m, d, q)
        M_out[self._lower] = M_out[self._upper]  # some Pinocchio versions fill only the upper triangle
        b_out[:] = pin.nonLinearEffects(m, d, q, dq) + self._friction(dq)

    def mass_matrix(self, q) -> np.ndarray:
        M = self._pin.crba(self._model, self._data, check_vector("q", q, self.n)).copy()
        M[self._lower] = M[self._upper]
        return M

    def coriolis_matrix(self, q, dq) -> np.ndarray:
        q, dq = check_vector("q", q, self.n), check_vector("dq", dq, self.n)
        return self._pin.computeCoriolisMatrix(self._model, self._data, q, dq).copy()

    def gravity(self, q) -> np.ndarray:
        return self._pin.computeGeneralizedGravity(self._model, self._data, check_vector("q", q, self.n)).copy()

    def bias(self, q, dq) -> np.ndarray:
        q, dq = check_vector("q", q, self.n), check_vector("dq", dq, self.n)
        return self._pin.nonLinearEffects(self._model, self._data, q, dq).copy() + self._friction(dq)

    def forward_dynamics(self, q, dq, tau) -> np.ndarray:
        """qdd = M^-1 (tau - C dq - G - friction), by the articulated-body algorithm."""
        return self._pin.aba(self._model, self._data, q, dq, tau - self._friction(dq)).copy()
