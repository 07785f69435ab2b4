"""Task-space tracking (``metrics.frame``): where a frame of the robot is, against where the
reference puts it.

The frame (a URDF link or joint frame, an MJCF body) is placed by the plant model's forward
kinematics at the logged q (``frame_position``) and at q_d (``frame_reference``), both (K, 3) in
the world frame, m. ``summary.json`` then has ``task_rms`` and ``task_max``: the RMS and the
largest distance between the two over t >= ``metrics.transient``, and the plots a task-space
error figure.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .errors import ConfigError


def check_frame(model, name: str, q: np.ndarray) -> None:
    """Refuse a frame the model does not have, or a model without kinematics (the closed-form
    arm), before the run."""
    if not hasattr(model, "frame_positions"):
        raise ConfigError(f"metrics.frame = {name!r}: the {type(model).__name__} plant has no named frames; "
                          "metrics.frame needs a URDF (plant.kind = 'pinocchio') or MJCF (plant.kind = 'mujoco') model")
    model.frame_positions(name, q)


def with_frame(result, model, name: str):
    """``result`` with the frame's position at q and at q_d."""
    return dataclasses.replace(result, frame_position=model.frame_positions(name, result.q),
                               frame_reference=model.frame_positions(name, result.qd))


def task_metrics(t: np.ndarray, position: np.ndarray, reference: np.ndarray, transient: float) -> dict:
    """task_rms and task_max (m) of the distance between the frame and its reference over
    t >= transient (None: no such sample)."""
    late = t >= transient
    if not late.any():
        return {"task_rms": None, "task_max": None}
    d = np.linalg.norm(position[late] - reference[late], axis=1)
    return {"task_rms": float(np.sqrt(np.mean(d ** 2))), "task_max": float(d.max())}
