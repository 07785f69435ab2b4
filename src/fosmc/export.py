"""Results in the formats the field exchanges: a pandas table, CSV, MATLAB ``.mat`` and Parquet
(``fosmc export data``, [`fosmc.result.Result.to_pandas`][fosmc.result.Result.to_pandas],
[`to_mat`][fosmc.result.Result.to_mat]).

A run becomes one row per logged sample: ``t`` and, per signal, one column per joint named
``<signal>.<joint name>`` (``xi.1`` … ``xi.3`` for the three robust-gain estimates); the units
of each signal are in ``UNITS`` (and in the table's ``attrs``, the ``.mat`` struct's ``units``
field and the CSV header, ``q.joint1 [rad]``). The ``.mat`` file holds one struct, ``fosmc``:
``t`` (K x 1) and each signal as a K x n matrix, ``joint_names``, ``units``, ``info`` (the
run's RunInfo), ``summary`` (summary.json, when there is one) and ``config`` (the config as TOML
text): ``s = load('run.mat'); plot(s.fosmc.t, s.fosmc.q)``. A study's ``results.parquet`` is a
table already; as ``.mat`` its columns become the fields of ``fosmc.results``. Every file is
written to a temporary name and renamed, so a killed export leaves no half-written file.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from .errors import OptionError, OutputError

FORMATS = ("csv", "mat", "parquet")
# a prismatic joint's position is in m (its velocity m/s, its force N) where a revolute one's is in rad
UNITS = {
    "t": "s", "q": "rad or m", "dq": "rad/s or m/s", "qd": "rad or m", "dqd": "rad/s or m/s", "e1": "rad or m",
    "tau": "N m or N", "tau_cmd": "N m or N", "tau_d": "N m or N", "s": "rad/s or m/s", "e2": "rad/s or m/s",
    "xi": "1", "q_hat": "rad or m", "dq_hat": "rad/s or m/s",
}


def _joint_names(result) -> list[str]:
    n = result.q.shape[1]
    names = list(result.info.joint_names)
    return names if len(names) == n else [f"joint{i + 1}" for i in range(n)]


def _columns(name: str, width: int, joints: list[str]) -> list[str]:
    labels = [str(k + 1) for k in range(width)] if name == "xi" or width != len(joints) else joints
    return [f"{name}.{label}" for label in labels]


def to_pandas(result):
    """The run as a DataFrame (module docstring); ``attrs`` holds ``units``, ``joint_names`` and
    ``info``."""
    import pandas as pd

    joints = _joint_names(result)
    data: dict[str, np.ndarray] = {"t": result.t}
    for name, values in result.signals().items():
        if name == "t":
            continue
        values = np.asarray(values)
        for col, column in zip(_columns(name, values.shape[1], joints), values.T):
            data[col] = column
    df = pd.DataFrame(data)
    df.attrs.update(units=dict(UNITS), joint_names=joints, info=result.info.to_dict())
    return df


def _atomic(path: Path, write) -> Path:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _mat_value(v: Any) -> Any:
    """A JSON-like value as what scipy.io.savemat writes: dicts as structs, None as empty."""
    if v is None:
        return np.zeros((0, 0))
    if isinstance(v, dict):
        return {str(k).replace(".", "_").replace("-", "_"): _mat_value(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v) and v:
            return np.asarray(v, dtype=float)
        return np.array([_mat_value(x) for x in v], dtype=object) if v else np.zeros((0, 0))
    return v


def to_mat(result, path: str | Path, *, summary: dict | None = None, config_toml: str | None = None) -> Path:
    """Write the run as the ``fosmc`` struct of a MATLAB ``.mat`` file (module docstring)."""
    from scipy.io import savemat

    s: dict[str, Any] = {"t": result.t.reshape(-1, 1)}
    for name, values in result.signals().items():
        if name != "t":
            s[name] = np.asarray(values)
    s["joint_names"] = np.array(_joint_names(result), dtype=object)
    s["units"] = dict(UNITS)
    s["info"] = _mat_value(json.loads(json.dumps(result.info.to_dict(), default=float)))
    if summary is not None:
        s["summary"] = _mat_value(summary)
    if config_toml is not None:
        s["config"] = config_toml
    return _atomic(Path(path), lambda tmp: savemat(str(tmp), {"fosmc": s}, oned_as="column", format="5", appendmat=False))


def _study_table(directory: Path):
    import pandas as pd

    return pd.read_parquet(directory / "results.parquet")


def export_data(source: str | Path, fmt: str, out: str | Path | None = None, *, overwrite: bool = False) -> Path:
    """``fosmc export data``: the run (a directory with result.npz) or study (results.parquet)
    in ``source`` as ``fmt`` into ``out`` (default: beside the directory, ``<source>.<fmt>``:
    the run's own directory stays as fosmc wrote it)."""
    from .result import Result

    if fmt not in FORMATS:
        raise OptionError("--format", fmt, f"one of {list(FORMATS)}")
    source = Path(source)
    is_run = (source / "result.npz").is_file() and (source / "result.json").is_file()
    is_study = (source / "results.parquet").exists()
    if not (is_run or is_study):
        raise OutputError(f"{str(source)!r} holds neither a run (result.npz, written by fosmc run) nor a study "
                          "(results.parquet, written by fosmc sweep)")
    target = Path(out) if out is not None else source.resolve().with_name(f"{source.resolve().name}.{fmt}")
    if target.is_dir():
        raise OutputError(f"--out = {str(target)!r} is a directory; give a file name, e.g. {target / ('run.' + fmt)}")
    if target.exists() and not overwrite:
        raise OutputError(f"--out = {str(target)!r} exists; add --overwrite to replace it")
    target.parent.mkdir(parents=True, exist_ok=True)
    if is_run:
        result = Result.load(source)
        summary_file, config_file = source / "summary.json", source / "config.toml"
        summary = json.loads(summary_file.read_text()) if summary_file.is_file() else None
        config = config_file.read_text() if config_file.is_file() else None
        if fmt == "mat":
            return to_mat(result, target, summary=summary, config_toml=config)
        df = to_pandas(result)
        if fmt == "csv":
            header = [c if c == "t" else f"{c} [{UNITS[c.split('.')[0]]}]" for c in df.columns]
            return _atomic(target, lambda tmp: df.to_csv(tmp, index=False, header=header, float_format="%.17g"))
        return _atomic(target, lambda tmp: df.to_parquet(tmp, index=False))
    table = _study_table(source)
    if fmt == "mat":
        from scipy.io import savemat

        cols = {str(c).replace(".", "_").replace(",", "__"): (table[c].to_numpy(dtype=float) if table[c].dtype.kind in "fiub"
                                                               else np.array(table[c].astype(str), dtype=object))
                for c in table.columns}
        return _atomic(target, lambda tmp: savemat(str(tmp), {"fosmc": {"results": cols,
                                                                       "columns": np.array(list(table.columns), dtype=object)}},
                                                   oned_as="column", format="5", appendmat=False))
    if fmt == "csv":
        return _atomic(target, lambda tmp: table.to_csv(tmp, index=False, float_format="%.17g"))
    return _atomic(target, lambda tmp: table.to_parquet(tmp, index=False))
