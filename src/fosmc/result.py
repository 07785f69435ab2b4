"""The result of one simulation, and its on-disk format.

A result directory holds ``result.npz`` (every logged signal, time-major, uncompressed: a
10 s paper run is 20 MB and saves in about 20 ms, where compression took 0.65 s for a third
of the size) and ``result.json`` (the [`RunInfo`][fosmc.result.RunInfo]: status, message, engine, the full
config, seed, package versions, label). Signals:

===========  ===========  ===========================================
name         shape        meaning
===========  ===========  ===========================================
t            (K,)         control sample times t_k = k control_dt (sim.control_dt, default sim.dt)
q, dq        (K, n)       joint angles and rates (rad, rad/s)
qd, dqd      (K, n)       reference and its rate
e1           (K, n)       tracking error q - qd
tau          (K, n)       torque applied over [t_k, t_k+1) (N m), within the actuator's box (what reaches the joint
                          unless faults or a lag act: then tau_delivered)
tau_cmd      (K, n)       torque the law commanded at t_k (= tau without a torque limit)
tau_d        (K, n)       disturbance at t_k (N m)
s            (K, n)       sliding variable
e2           (K, n)       e1' + mu1 e1^[mu11] + mu2 e1^[mu22] (NaN for laws without it)
xi           (K, 3)       adaptive estimates used at t_k
q_hat, dq_hat (K, n)      with an estimator or [detection]: the q and dq the law read at t_k
tau_delivered (K, n)      with faults or an actuator lag (fosmc.faults): the torque the actuator delivers at t_k
residual     (K, n)       with [detection] (fosmc.detection): the momentum observer's residual (N m)
frame_position, frame_reference (K, 3)  with metrics.frame (fosmc.task): that frame at q and at q_d (m)
===========  ===========  ===========================================
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

SIGNALS = ("t", "q", "dq", "qd", "dqd", "e1", "tau", "tau_d", "s", "e2", "xi", "tau_cmd")
ESTIMATES = ("q_hat", "dq_hat")  # logged only with an estimator (None otherwise)
DELIVERED = ("tau_delivered",)  # logged only with faults or an actuator lag (None otherwise)
RESIDUAL = ("residual",)  # only with [detection]
FRAME = ("frame_position", "frame_reference")  # only with metrics.frame
OPTIONAL = (*ESTIMATES, *DELIVERED, *RESIDUAL, *FRAME)


@dataclass(frozen=True)
class RunInfo:
    """What a result knows about its run. ``status`` is ``ok`` or ``diverged`` (then
    ``message`` says when and why); ``engine`` is ``compiled`` or ``python``; ``config`` is the
    config as a dict (None for scenarios built by hand); ``warnings`` are the warnings fosmc
    issued for the run."""

    status: str = "ok"
    message: str = ""
    label: str = ""
    engine: str = ""
    plant_dt: float = float("nan")
    t_final: float = float("nan")
    n_joints: int = 0
    disturbance_hold: str = ""
    noise_q: float | tuple[float, ...] = 0.0  # one value, or one per joint as configured
    noise_dq: float | tuple[float, ...] = 0.0
    control_dt: float = float("nan")
    torque_limit: tuple[float, ...] | None = None
    seed: int | None = None
    t1_bound: float | None = None
    joint_names: tuple[str, ...] = ()
    config: dict[str, Any] | None = field(default=None, repr=False)
    versions: dict[str, str] = field(default_factory=dict, repr=False)
    warnings: tuple[str, ...] = ()
    # the waypoints the reference passes through ({"t": [...], "q": [[...], ...]}), for the plots
    reference_marks: dict[str, list] | None = field(default=None, repr=False)
    faults: tuple[dict, ...] = ()  # the run's [[fault]] tables (fosmc.faults.FaultSpec.describe)
    # [detection]: the observer's settings and each joint's first alarm time (s; None: none)
    detection: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["joint_names"] = list(self.joint_names)
        d["warnings"] = list(self.warnings)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "RunInfo":
        names = {f.name for f in dataclasses.fields(cls)}
        d = {("plant_dt" if k == "dt" else k): v for k, v in d.items()}  # earlier result.json files: "dt"
        kw = {k: v for k, v in d.items() if k in names}
        for key in ("joint_names", "warnings", "faults"):
            if key in kw:
                kw[key] = tuple(kw[key])
        for key in ("torque_limit", "noise_q", "noise_dq"):  # lists in JSON
            if isinstance(kw.get(key), list):
                kw[key] = tuple(kw[key])
        return cls(**kw)


@dataclass(frozen=True, eq=False)
class MetricSignals:
    """The signals the metrics read, at every sample, kept beside a result whose logs are
    thinned (``sim.log_every``)."""

    t: np.ndarray
    e1: np.ndarray
    tau: np.ndarray
    xi: np.ndarray
    tau_cmd: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class Result:
    """Every logged signal of one run (see the module docstring) and its [`RunInfo`][fosmc.result.RunInfo].
    ``full``: when the logs keep only every K-th sample, the signals the metrics need at every
    sample (in memory only; a saved and reloaded result has none)."""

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
    info: RunInfo = RunInfo()
    full: MetricSignals | None = field(default=None, repr=False)
    tau_cmd: np.ndarray | None = field(default=None, repr=False)
    q_hat: np.ndarray | None = field(default=None, repr=False)
    dq_hat: np.ndarray | None = field(default=None, repr=False)
    tau_delivered: np.ndarray | None = field(default=None, repr=False)
    residual: np.ndarray | None = field(default=None, repr=False)
    frame_position: np.ndarray | None = field(default=None, repr=False)
    frame_reference: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.tau_cmd is None:  # no torque box (or a result saved before tau_cmd was logged)
            object.__setattr__(self, "tau_cmd", self.tau)

    @property
    def status(self) -> str:
        return self.info.status

    @property
    def label(self) -> str:
        return self.info.label

    @property
    def sample_dt(self) -> float:
        """The spacing of the logged samples: control_dt, times sim.log_every when thinned."""
        return float(self.t[1] - self.t[0]) if self.t.size > 1 else float("nan")

    def replace(self, **info_changes) -> "Result":
        """The same signals with some RunInfo fields changed (e.g. ``label=``)."""
        return dataclasses.replace(self, info=dataclasses.replace(self.info, **info_changes))

    def thinned(self, every: int, *, keep_full: bool = True) -> "Result":
        """Every ``every``-th sample (and the last); with ``keep_full`` the metric signals of
        every sample ride along in ``full`` so the summary is unchanged."""
        idx = thin_index(self.t.size, every)
        full = None
        if keep_full:
            full = self.full or MetricSignals(self.t, self.e1, self.tau, self.xi, self.tau_cmd)
        arrays = {name: getattr(self, name)[idx] for name in SIGNALS if name != "tau_cmd"}
        estimates = {name: getattr(self, name)[idx] for name in OPTIONAL if getattr(self, name) is not None}
        boxed = self.tau_cmd is not self.tau
        return Result(**arrays, **estimates, info=self.info, full=full, tau_cmd=self.tau_cmd[idx] if boxed else None)

    def to_pandas(self):
        """Every logged signal as a DataFrame, one column per signal and joint
        ([`fosmc.export`][fosmc.export]; needs pandas, ``fosmc[studies]``)."""
        from .export import to_pandas

        return to_pandas(self)

    def to_mat(self, path: str | Path, **extra) -> Path:
        """Write a MATLAB ``.mat`` file holding the struct ``fosmc`` ([`fosmc.export.to_mat`][fosmc.export.to_mat])."""
        from .export import to_mat

        return to_mat(self, path, **extra)

    def signals(self) -> dict[str, np.ndarray]:
        """Every signal by name, the estimates only when they were logged."""
        return {name: getattr(self, name) for name in (*SIGNALS, *OPTIONAL) if getattr(self, name) is not None}

    def save(self, directory: str | Path) -> Path:
        """Write result.npz and result.json into ``directory``; each file is written to a
        temporary name first and renamed, so a killed save never leaves a half-written file."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        tmp = directory / "result.npz.tmp"
        signals = self.signals()
        if np.array_equal(self.tau_cmd, self.tau, equal_nan=True):
            del signals["tau_cmd"]  # no torque box acted: tau_cmd is tau (and load gives it back)
        with open(tmp, "wb") as fh:
            np.savez(fh, **signals)
        os.replace(tmp, directory / "result.npz")
        tmp = directory / "result.json.tmp"
        tmp.write_text(json.dumps(self.info.to_dict(), indent=2, default=_json_default))
        os.replace(tmp, directory / "result.json")
        return directory

    @classmethod
    def load(cls, directory: str | Path) -> "Result":
        directory = Path(directory)
        with np.load(directory / "result.npz") as data:
            arrays = {name: data[name] for name in (*SIGNALS, *OPTIONAL) if name in data.files}
        info = RunInfo.from_dict(json.loads((directory / "result.json").read_text()))
        return cls(**arrays, info=info)


def thin_index(k: int, every: int) -> np.ndarray:
    """Rows 0, every, 2 every, ... of k samples, and always the last."""
    return np.unique(np.r_[np.arange(0, k, every), k - 1]) if k else np.zeros(0, dtype=int)


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
