"""What ``fosmc model inspect`` prints: a model's joints and its dynamics at one state."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError


def inspect_model(path: str | Path, q=None, dq=None, gravity=None, locked: dict[str, float] | None = None
                  ) -> dict[str, Any]:
    """Joints (with the file's limits), M, C (matrix), G and the bias C dq + G at (q, dq) (zeros
    by default), from Pinocchio for a ``.urdf`` and from MuJoCo for anything else (MJCF);
    ``locked`` joints are frozen first (the reduced model is what is shown)."""
    from ..build import load_model, model_backend

    model = load_model(str(path), gravity=gravity, locked=locked or None)
    n = model.n
    q = np.zeros(n) if q is None or len(q) == 0 else np.asarray(q, dtype=float)
    dq = np.zeros(n) if dq is None or len(dq) == 0 else np.asarray(dq, dtype=float)
    for name, v in (("--q", q), ("--dq", dq)):
        if v.shape != (n,):
            raise ConfigError(f"{name} needs {n} values (one per joint of {Path(path).name}), got {v.size}")
    links = model.links()
    lo, hi = model.position_limits()
    velocity = getattr(model, "velocity_limits", lambda: np.full(n, np.inf))()

    def finite(v):
        return [float(x) if np.isfinite(x) else None for x in v]

    M = model.mass_matrix(q)
    return {
        "warnings": findings(model, str(path), q, M),
        "path": str(path),
        "backend": model_backend(str(path)),
        "n_joints": n,
        "joint_names": list(model.joint_names),
        "joint_types": list(model.joint_types),
        "locked_joints": dict(model.locked),
        "position_limits": [finite(lo), finite(hi)],
        "velocity_limits": finite(velocity),
        "effort_limits": finite(model.torque_limits()),
        "gravity": model.gravity_vector.tolist(),
        "link_masses": [b.mass for b in links],
        "q": q.tolist(),
        "dq": dq.tolist(),
        "M": M.tolist(),
        "C": model.coriolis_matrix(q, dq).tolist(),
        "G": model.gravity(q).tolist(),
        "bias": model.bias(q, dq).tolist(),
    }


def findings(model, path: str, q: np.ndarray, M: np.ndarray) -> list[str]:
    """What ``fosmc run`` would refuse or warn about in this model, each naming the element: a
    link without mass or rotational inertia, an M(q) that is not positive definite, q outside the
    file's limits, and (an MJCF) an actuator the MuJoCo plant cannot drive."""
    out = []
    names = model.joint_names
    for i, link in enumerate(model.links()):
        if link.mass <= 0 or not np.any(np.asarray(link.inertia) != 0):
            what = "no mass" if link.mass <= 0 else "no rotational inertia"
            out.append(f"the link moved by joint {names[i]!r} has {what}: fosmc run needs a positive-definite M(q)")
    lam = np.linalg.eigvalsh(0.5 * (M + M.T))
    if not lam[0] > 1e-12 * max(abs(lam[-1]), 1.0):
        out.append(f"M(q) at this q is not positive definite (smallest eigenvalue {lam[0]:.3g}): fosmc run refuses it")
    lo, hi = model.position_limits()
    for i in range(model.n):
        if not lo[i] <= q[i] <= hi[i]:
            out.append(f"q[{i}] = {q[i]:g} is outside joint {names[i]!r}'s limits [{lo[i]:g}, {hi[i]:g}]")
    from ..build import model_backend

    if model_backend(path) == "mujoco":
        from ..plants.mujoco_plant import MujocoPlant

        try:
            MujocoPlant(model, 1e-4)
        except ConfigError as e:
            out.append(f"{e} (fosmc run with plant.kind = 'mujoco' refuses it)")
    return out


def format_report(info: dict[str, Any]) -> str:
    """The inspection as readable text."""
    def mat(a) -> str:
        return np.array2string(np.asarray(a), precision=6, suppress_small=True, max_line_width=120)

    def lim(x) -> str:
        return "-" if x is None else f"{x:g}"

    joints = [f"  {n:16s} {t:10s} position [{lim(lo)}, {lim(hi)}]  velocity {lim(v)}  effort {lim(e)}"
              for n, t, lo, hi, v, e in zip(info["joint_names"], info["joint_types"], *info["position_limits"],
                                            info["velocity_limits"], info["effort_limits"])]
    locked = ", ".join(f"{k} = {v:g}" for k, v in info["locked_joints"].items())
    lines = [
        f"{info['path']}  [{info['backend']}]",
        *(f"warning: {w}" for w in info["warnings"]),
        f"joints ({info['n_joints']}{', locked: ' + locked if locked else ''}):", *joints,
        f"link masses (kg): {mat(info['link_masses'])}   gravity: {mat(info['gravity'])}",
        f"at q = {mat(info['q'])}, dq = {mat(info['dq'])}:",
        "M =", mat(info["M"]), "C =", mat(info["C"]),
        f"G = {mat(info['G'])}", f"C dq + G = {mat(info['bias'])}",
    ]
    return "\n".join(lines)
