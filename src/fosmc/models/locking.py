"""Which joints ``plant.locked_joints`` freezes, and where: shared by the URDF and MJCF loaders.

``plant.locked_joints`` is either ``{ name = position }`` or a list of names; a named joint
without a position is frozen at 0, or at its nearer limit when 0 lies outside its limits (a
Panda's fourth joint has limits [-3.07, -0.07] rad: it is frozen at -0.07).

A URDF ``<mimic>`` joint follows its leader (q_mimic = multiplier q_leader + offset). fosmc does
not simulate the coupling; it freezes the pair: naming either joint freezes both, the other at
the position the coupling gives it. A mimic pair of which neither joint is named is refused,
naming the pair and the fix.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

from ..errors import ConfigError


@dataclass(frozen=True)
class Mimic:
    """q_joint = multiplier q_leader + offset."""

    joint: str
    leader: str
    multiplier: float = 1.0
    offset: float = 0.0


def as_mapping(locked) -> dict[str, float | None]:
    """``plant.locked_joints`` as name -> position (None: the default position)."""
    if locked is None:
        return {}
    if isinstance(locked, Mapping):
        return {str(k): (None if v is None else float(v)) for k, v in locked.items()}
    return {str(name): None for name in locked}


def default_position(lower: float, upper: float) -> float:
    """0, or the nearer limit when 0 lies outside [lower, upper] (an unlimited side is +-inf)."""
    return min(max(0.0, lower), upper)


def resolve(locked, limits: Mapping[str, tuple[float, float]], mimics: list[Mimic] = ()) -> dict[str, float]:
    """The position of every joint to freeze: ``locked`` with defaults filled in from ``limits``
    (name -> (lower, upper); a name not in it keeps its None for the loader to refuse), and each
    mimic pair completed (the module docstring)."""
    out = {}
    for name, value in as_mapping(locked).items():
        if value is None and name in limits:
            value = default_position(*limits[name])
        out[name] = value
    for m in mimics:
        if m.joint in out and m.leader not in out:
            if m.multiplier == 0.0:
                raise ConfigError(f"plant.locked_joints: joint {m.joint!r} mimics {m.leader!r} with multiplier 0; "
                                  f"name {m.leader!r} to freeze it")
            out[m.leader] = (out[m.joint] - m.offset) / m.multiplier
        elif m.leader in out and m.joint not in out:
            out[m.joint] = m.multiplier * out[m.leader] + m.offset
        elif m.joint not in out:
            raise ConfigError(f"joint {m.joint!r} mimics {m.leader!r} (<mimic>): fosmc does not simulate the coupling; "
                              f"freeze the pair by naming either in plant.locked_joints (e.g. plant.locked_joints = "
                              f"[{m.leader!r}], or fosmc model inspect --lock {m.leader}=0)")
    return out
