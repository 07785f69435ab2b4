"""The result of one simulation, and its on-disk format.

A result directory holds ``result.npz`` (every logged signal, time-major) and ``result.json``
(metadata: status, message, the full config, seed, package versions, controller label). Signals:

===========  ===========  ===========================================
name         shape        meaning
===========  ===========  ===========================================
t            (K,)         sample times t_k = k dt
q, dq        (K, n)       joint angles and rates (rad, rad/s)
qd, dqd      (K, n)       reference and its rate
e1           (K, n)       tracking error q - qd
tau          (K, n)       control torque held over [t_k, t_k+1) (N m)
tau_d        (K, n)       disturbance at t_k (N m)
s            (K, n)       sliding variable
e2           (K, n)       e1' + mu1 e1^[mu11] + mu2 e1^[mu22] (NaN for laws without it)
xi           (K, 3)       adaptive estimates used at t_k
===========  ===========  ===========================================
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

SIGNALS = ("t", "q", "dq", "qd", "dqd", "e1", "tau", "tau_d", "s", "e2", "xi")


@dataclass
class Result:
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    qd: np.ndarray
    dqd: np.ndarray
    e1: np.ndarray
    tau: np.ndarray
    tau_d: np.ndarray
    s: np.ndarray
    e2: np.ndarray
    xi: np.ndarray
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def status(self) -> str:
        return self.metadata.get("status", "ok")

    @property
    def label(self) -> str:
        return self.metadata.get("label", "")

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0]) if self.t.size > 1 else float("nan")

    def truncated(self, k: int) -> "Result":
        """The first k samples."""
        arrays = {name: getattr(self, name)[:k].copy() for name in SIGNALS}
        return Result(**arrays, metadata=dict(self.metadata))

    def save(self, directory: str | Path) -> Path:
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(directory / "result.npz", **{name: getattr(self, name) for name in SIGNALS})
        (directory / "result.json").write_text(json.dumps(self.metadata, indent=2, default=_json_default))
        return directory

    @classmethod
    def load(cls, directory: str | Path) -> "Result":
        directory = Path(directory)
        with np.load(directory / "result.npz") as data:
            arrays = {name: data[name] for name in SIGNALS}
        metadata = json.loads((directory / "result.json").read_text())
        return cls(**arrays, metadata=metadata)


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
