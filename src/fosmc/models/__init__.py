"""Euler-Lagrange models: the protocol and the paper's two-link arm."""

from .base import RigidBodyModel, forward_dynamics, inverse_dynamics
from .compiled import CompiledModel
from .two_link import TwoLinkArm

__all__ = ["RigidBodyModel", "TwoLinkArm", "CompiledModel", "forward_dynamics", "inverse_dynamics"]
