"""Studies of many runs from one TOML file: grids and seeded random draws over any config keys.

A study names a base config, fixed overrides (``set``), a grid (every combination of the listed
values) and random draws (``n`` per grid point, seeded)::

    [study]
    name = "beta"
    base = "paper"                     # built-in config name or path (relative to the study file)
    n = 0                              # random draws per grid point (0: the grid alone)
    seed = 0
    [study.set]
    "sim.t_final" = 2.0
    [study.grid]
    "controller.beta" = [0.5, 0.7, 0.9, 0.99]
    "controller.switching,controller.boundary_layer" = [["sign", 0.0], ["tanh", 0.01]]  # keys that move together
    [study.random]
    "uncertainty.seed" = { integers = [0, 1000000] }
    "disturbance.amplitude" = { uniform = [0.1, 0.5], size = 2 }

Every run has a ``run_id``: a hash of its overrides, so the same study maps to the same ids.
Results go to one table, ``DIR/results.parquet`` (one row per run: run_id, the overridden keys,
status, message, the run's warnings, wall time and every metric of the summary, per joint in
columns ``e_rms_1``, ...). The table is rewritten atomically as runs finish; running the same study again skips the
run_ids already in it, so an interrupted study resumes and loses at most the runs in flight. A
run that diverges or fails is a row with its status and message; the study goes on.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import time
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Callable

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from .errors import ConfigError

RESULTS = "results.parquet"
FLUSH_SECONDS = 2.0


class RandomSpec(BaseModel):
    """One random parameter: exactly one of uniform/normal/integers/choice; ``size`` > 1 draws a list."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    uniform: tuple[float, float] | None = None
    loguniform: tuple[float, float] | None = None
    normal: tuple[float, float] | None = None
    integers: tuple[int, int] | None = None
    choice: list[Any] | None = None
    size: int = Field(1, ge=1)

    def draw(self, rng: np.random.Generator) -> Any:
        k = self.size
        if self.uniform is not None:
            v = rng.uniform(*self.uniform, k)
        elif self.loguniform is not None:
            lo, hi = self.loguniform
            v = np.exp(rng.uniform(math.log(lo), math.log(hi), k))
        elif self.normal is not None:
            v = rng.normal(*self.normal, k)
        elif self.integers is not None:
            v = rng.integers(self.integers[0], self.integers[1], k)
        else:
            return self.choice[int(rng.integers(len(self.choice)))]
        out = [x.item() for x in v]
        return out[0] if k == 1 else out


class StudySpec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    name: str = "study"
    description: str = ""
    base: str = "paper"
    n: int = Field(0, ge=0)
    seed: int = 0
    set: dict[str, Any] = {}
    grid: dict[str, list[Any]] = {}
    random: dict[str, RandomSpec] = {}
    workers: int = Field(0, ge=0, description="processes; 0 = every core")


@dataclass(frozen=True)
class PlannedRun:
    run_id: str
    overrides: dict[str, Any]


def run_id(overrides: dict[str, Any]) -> str:
    return hashlib.sha1(json.dumps(overrides, sort_keys=True).encode()).hexdigest()[:16]


def plan(spec: StudySpec) -> list[PlannedRun]:
    """Every run of the study, in a fixed order: grid points, each with ``n`` seeded draws."""
    for key, rs in spec.random.items():
        given = [f for f in ("uniform", "loguniform", "normal", "integers", "choice") if getattr(rs, f) is not None]
        if len(given) != 1:
            raise ConfigError(f"study.random.{key}: give exactly one of uniform, loguniform, normal, integers, "
                              f"choice (got {given or 'none'})")
    for key, values in spec.grid.items():
        if not values:
            raise ConfigError(f"study.grid.{key}: needs at least one value")
    keys = list(spec.grid)
    points = []
    for combo in itertools.product(*(spec.grid[k] for k in keys)):
        point: dict[str, Any] = {}
        for key, value in zip(keys, combo):
            names = [k.strip() for k in key.split(",")]
            if len(names) == 1:
                point[key] = value
                continue
            if not isinstance(value, list) or len(value) != len(names):
                raise ConfigError(f"study.grid.{key!r}: each value must be a list of {len(names)} (one per key)")
            point.update(zip(names, value))
        points.append(point)
    if spec.random and spec.n == 0:
        raise ConfigError("study.n must be >= 1 when study.random is given")
    rng = np.random.default_rng(spec.seed)
    runs = []
    for point in points:
        for i in range(spec.n if spec.random else 1):
            draw = {key: rs.draw(rng) for key, rs in spec.random.items()}
            overrides = {**spec.set, **point, **draw}
            runs.append(PlannedRun(run_id({**overrides, "_draw": i if spec.random else 0}), overrides))
    ids = [r.run_id for r in runs]
    if len(set(ids)) != len(ids):
        raise ConfigError("the study plans the same run twice (repeated grid values or random draws)")
    return runs


def builtin_studies() -> list[str]:
    return sorted(p.name[:-5] for p in resources.files("fosmc.studies").iterdir() if p.name.endswith(".toml"))


def load_study(source: str | Path, overrides: dict[str, Any] | None = None) -> StudySpec:
    """A study TOML path or built-in study name; ``overrides`` like ``{"study.n": 200}``."""
    path = Path(source)
    if path.is_file():
        data = tomllib.loads(path.read_text())
        base_dir = path.resolve().parent
    elif str(source) in builtin_studies():
        data = tomllib.loads(resources.files("fosmc.studies").joinpath(f"{source}.toml").read_text())
        base_dir = None
    else:
        raise ConfigError(f"study {str(source)!r} is neither a file nor a built-in study ({', '.join(builtin_studies())})")
    if set(data) != {"study"}:
        raise ConfigError(f"a study file holds one [study] table, found {sorted(data)}")
    table = dict(data["study"])
    for key, value in (overrides or {}).items():
        if not key.startswith("study."):
            raise ConfigError(f"--set {key}: study keys start with 'study.' (e.g. study.n=200)")
        table[key[len("study."):]] = value
    if base_dir is not None and not Path(table.get("base", "paper")).is_absolute():
        candidate = base_dir / table.get("base", "paper")
        if candidate.is_file():
            table["base"] = str(candidate)
    try:
        return StudySpec.model_validate(table)
    except ValidationError as err:
        msgs = [f"study.{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in err.errors()]
        raise ConfigError("; ".join(msgs)) from None


def _read(path: Path):
    import pandas as pd

    return pd.read_parquet(path) if path.is_file() else None


def _write(rows: list[dict[str, Any]], old, path: Path) -> None:
    import pandas as pd

    df = pd.DataFrame(rows)
    if old is not None:
        df = pd.concat([old, df], ignore_index=True)
    tmp = path.with_suffix(".parquet.tmp")
    df.to_parquet(tmp, index=False)
    os.replace(tmp, path)


def sweep(spec: StudySpec, out: str | Path, *, workers: int | None = None, signals: bool = False,
          scheduler: str | None = None, progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """Run (or resume) ``spec`` into ``out``; returns counts and the table path. Runs go through
    :func:`fosmc.many.iter_runs`: local worker processes, or Dask when ``scheduler`` is
    ``"local-cluster"`` or a scheduler address."""
    from .many import Job, iter_runs

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / RESULTS
    planned = plan(spec)
    old = _read(path)
    done = set(old["run_id"]) if old is not None else set()
    todo = [p for p in planned if p.run_id not in done]
    (out / "study.json").write_text(json.dumps(spec.model_dump(mode="json"), indent=2))
    n_workers = workers or spec.workers or os.cpu_count() or 1
    rows: list[dict[str, Any]] = []
    total, finished = len(todo), 0
    if progress is not None:
        progress(0, total)
    last_flush = time.monotonic()
    t0 = time.perf_counter()
    jobs = [Job(base=spec.base, overrides=p.overrides, key=p.run_id) for p in todo]
    backend = "processes" if scheduler is None else "dask"
    for record in iter_runs(jobs, backend=backend, workers=n_workers, scheduler=scheduler,
                            save_dir=str(out / "signals") if signals else None, poll=FLUSH_SECONDS):
        if record is not None:
            rows.append(record.row())
            finished += 1
            if progress is not None:
                progress(finished, total)
        if rows and (time.monotonic() - last_flush >= FLUSH_SECONDS or finished == total):
            _write(rows, old, path)
            last_flush = time.monotonic()
    table = _read(path)
    status = table["status"].value_counts().to_dict() if table is not None else {}
    return {"path": str(path), "backend": scheduler or "processes", "planned": len(planned),
            "skipped": len(planned) - len(todo), "ran": len(todo),
            "status": {str(k): int(v) for k, v in status.items()}, "wall_time": time.perf_counter() - t0}
