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
Results go to one table, ``DIR/results.parquet`` (one row per run: run_id, the study's name
and spec hash, the overridden keys, status, message, the run's warnings, wall time and every
metric of the summary, per joint in columns ``e_rms_1``, ...). Runs are appended to it as they
finish and when the study is interrupted (SIGINT, SIGTERM), one Parquet part per flush
([`fosmc.studytable`][fosmc.studytable]: a flush costs what it adds; the parts are merged into one file when
the study completes), so nothing that finished is lost; running the same study again skips the
run_ids already in it (read as one column, kept as 8 bytes a run). A run that
diverges or fails is a row with its status and message; the study goes on.

Data safety: one study at a time per directory (a lock, ``DIR/.lock``, names the holder's pid);
a directory holding another study (another spec hash) is refused; a table that cannot be read
is reported with the way out (``rebuild=True`` / ``fosmc sweep --rebuild``).

Measurement noise: when a run is noisy (``sim.noise_q`` or ``sim.noise_dq`` > 0) and the study
does not set ``sim.noise_seed`` itself, the plan gives the run ``sim.noise_seed`` = the first 8
hex digits of its run_id as an integer, so every run draws its own noise sequence; the value
is a column of the table, and ``fosmc run BASE --set KEY=VALUE ...`` with the row's overrides
(``sim.noise_seed`` included) replays that run exactly.
"""

from __future__ import annotations

import collections
import contextlib
import hashlib
import itertools
import json
import math
import os
import signal
import threading
import time
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from . import studytable
from .errors import ConfigError, OutputError
from .many import Job, drain_after_interrupt, executor, iter_runs

RESULTS = "results.parquet"
LOCK = ".lock"
FLUSH_SECONDS = 2.0
NOISE_KEYS = ("sensor.noise_q", "sensor.noise_dq", "sim.noise_q", "sim.noise_dq")  # (older spelling last)


class RandomSpec(BaseModel):
    """One random parameter: exactly one of uniform/normal/integers/choice; ``size`` > 1 draws a list."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    uniform: tuple[float, float] | None = None
    loguniform: tuple[float, float] | None = None
    normal: tuple[float, float] | None = None
    integers: tuple[int, int] | None = None
    choice: list[Any] | None = None
    size: int = Field(1, ge=1)

    @model_validator(mode="after")
    def _one_valid_law(self) -> "RandomSpec":
        given = [f for f in ("uniform", "loguniform", "normal", "integers", "choice") if getattr(self, f) is not None]
        if len(given) != 1:
            raise ValueError(f"give exactly one of uniform, loguniform, normal, integers, choice (got "
                             f"{', '.join(given) or 'none'})")
        finite = lambda pair: all(math.isfinite(v) for v in pair)  # noqa: E731
        if self.uniform is not None and not (finite(self.uniform) and self.uniform[0] <= self.uniform[1]):
            raise ValueError(f"uniform = {list(self.uniform)}: needs finite [low, high] with low <= high")
        if self.loguniform is not None and not (finite(self.loguniform) and 0 < self.loguniform[0] <= self.loguniform[1]):
            raise ValueError(f"loguniform = {list(self.loguniform)}: needs [low, high] with 0 < low <= high")
        if self.normal is not None and not (finite(self.normal) and self.normal[1] >= 0):
            raise ValueError(f"normal = {list(self.normal)}: needs [mean, std] with std >= 0")
        if self.integers is not None and not self.integers[0] < self.integers[1]:
            raise ValueError(f"integers = {list(self.integers)}: needs [low, high) with low < high (high excluded)")
        if self.choice is not None and not self.choice:
            raise ValueError("choice = []: needs at least one value")
        return self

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


def _points(spec: StudySpec) -> list[dict[str, Any]]:
    for key, values in spec.grid.items():
        if not values:
            raise ConfigError(f"study.grid.{key}: needs at least one value")
    if spec.random and spec.n == 0:
        raise ConfigError("study.n must be >= 1 when study.random is given")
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
    return points


def check_values(spec: StudySpec) -> None:
    """Every value the grid and ``set`` give, each on its own over the base config, through the
    checks a run makes before its first step: a value no run can take (a gain outside its law's
    range, an unknown key) is refused before the study starts, naming the key and the value."""
    import warnings

    from .build import build_scenario
    from .config import load_config
    from .errors import FosmcError

    cases = [("study.set", dict(spec.set))]
    for point_key, values in spec.grid.items():
        names = [k.strip() for k in point_key.split(",")]
        for value in values:
            fields = {names[0]: value} if len(names) == 1 else (dict(zip(names, value)) if isinstance(value, list) else {})
            cases.append((f"study.grid.{point_key} = {json.dumps(value)}", {**spec.set, **fields}))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a run's warnings are the run's, not the plan's
        for where, overrides in cases:
            try:
                build_scenario(load_config(spec.base, overrides))
            except FosmcError as e:
                raise ConfigError(f"{where}: {e}") from None


# a rough cost model of one run for the estimate printed before a study starts: the compiled
# loop's cost per plant step (the paper arm: 1.6 us) and the per-run overhead of a worker (~5 ms)
PLANT_STEP_SECONDS = 1.6e-6
RUN_OVERHEAD_SECONDS = 5e-3
LARGE_STUDY = 1_000_000  # runs: a study this large starts only when asked twice (fosmc sweep --yes)


def estimate_seconds(spec: StudySpec, runs: int, workers: int) -> float:
    """About how long ``runs`` runs of the study take on ``workers`` processes (from the base
    config's horizon and step, with study.set applied; the grid may change them)."""
    from .config import load_config

    try:
        cfg = load_config(spec.base, dict(spec.set))
    except ConfigError as e:
        raise ConfigError(f"study.base = {spec.base!r} with study.set: {e}") from None
    per_run = cfg.sim.t_final / cfg.sim.dt * PLANT_STEP_SECONDS + RUN_OVERHEAD_SECONDS
    return runs * per_run / max(workers, 1)


def count(spec: StudySpec) -> int:
    """How many runs the study plans (without drawing them)."""
    return len(_points(spec)) * (spec.n if spec.random else 1)


def iter_plan(spec: StudySpec, base_noisy: bool | None = None) -> Iterator[PlannedRun]:
    """Every run of the study, in a fixed order (grid points, each with ``n`` seeded draws),
    drawn as they are needed. ``base_noisy``: whether the base config has measurement noise
    (None: read it), which decides which runs get their own ``sim.noise_seed``."""
    points = _points(spec)
    if base_noisy is None:
        base_noisy = _base_noisy(spec)
    twice = ConfigError("the study plans the same run twice (repeated grid values or random draws)")
    distinct = len({json.dumps(p, sort_keys=True) for p in points}) == len(points)
    if not distinct and not spec.random:
        raise twice
    # distinct grid points whose keys no draw overrides give distinct runs (a draw's index is
    # part of its run id): then no run id is kept, the plan's memory stays flat
    grid_keys = {k for p in points for k in p}
    seen: set[int] | None = None if distinct and not grid_keys & set(spec.random) else set()
    rng = np.random.default_rng(spec.seed)
    for point in points:
        for i in range(spec.n if spec.random else 1):
            draw = {key: rs.draw(rng) for key, rs in spec.random.items()}
            overrides = {**spec.set, **point, **draw}
            rid = run_id({**overrides, "_draw": i if spec.random else 0})
            if seen is not None:
                if int(rid, 16) in seen:
                    raise twice
                seen.add(int(rid, 16))
            if "sim.noise_seed" not in overrides and _noisy(overrides, base_noisy):
                overrides["sim.noise_seed"] = int(rid[:8], 16)
            yield PlannedRun(rid, overrides)


def plan(spec: StudySpec) -> list[PlannedRun]:
    """[`iter_plan`][fosmc.sweep.iter_plan] as a list."""
    return list(iter_plan(spec))


def _positive(v) -> bool:
    """A noise setting (one value or one per joint) that adds noise somewhere."""
    return any(_positive(x) for x in v) if isinstance(v, (list, tuple)) else isinstance(v, (int, float)) and v > 0


def _noisy(overrides: dict[str, Any], base_noisy: bool) -> bool:
    given = [overrides[k] for k in NOISE_KEYS if k in overrides]
    if any(_positive(v) for v in given):
        return True
    # a noisy base stays noisy unless the run sets both noises to 0 (in either spelling)
    zeroed = all(any(overrides.get(f"{table}.{key}") == 0 for table in ("sensor", "sim")) for key in ("noise_q", "noise_dq"))
    return base_noisy and not zeroed


def _base_noisy(spec: StudySpec) -> bool:
    from .config import load_config

    try:
        cfg = load_config(spec.base)
    except ConfigError as e:
        raise ConfigError(f"study.base = {spec.base!r}: {e}") from None
    return any(_positive(v) for v in cfg.noise())


def spec_hash(spec: StudySpec) -> str:
    """What identifies a study's runs: its spec without the worker count."""
    data = spec.model_dump(mode="json", exclude={"workers", "description"})
    return hashlib.sha1(json.dumps(data, sort_keys=True).encode()).hexdigest()[:12]


def builtin_studies() -> list[str]:
    return sorted(p.name[:-5] for p in resources.files("fosmc.studies").iterdir() if p.name.endswith(".toml"))


def load_study(source: str | Path, overrides: dict[str, Any] | None = None) -> StudySpec:
    """A study TOML path or built-in study name; ``overrides`` like ``{"study.n": 200}``."""
    path = Path(source)
    if path.is_file():
        from .config import read_toml

        data = read_toml(path, what="study")
        base_dir = path.resolve().parent
    elif str(source) in builtin_studies():
        data = tomllib.loads(resources.files("fosmc.studies").joinpath(f"{source}.toml").read_text())
        base_dir = None
    else:
        raise ConfigError(f"study {str(source)!r} is neither a file nor a built-in study ({', '.join(builtin_studies())})")
    if not isinstance(data, dict) or set(data) != {"study"} or not isinstance(data.get("study"), dict):
        raise ConfigError(f"a study file holds one [study] table, found {sorted(data)}")
    table = dict(data["study"])
    for key, value in (overrides or {}).items():
        if key.startswith("study."):
            table[key[len("study."):]] = value
        else:  # a key of the base config: set for every run (part of the study's identity, like study.set)
            from .config import Config

            if key.split(".")[0] not in Config.model_fields:
                raise ConfigError(f"--set {key}: neither a study key (they start with 'study.', e.g. study.n=200) nor "
                                  f"a key of the base config (e.g. sim.t_final=1, applied to every run)")
            table["set"] = {**table.get("set", {}), key: value}
    if base_dir is not None and not Path(table.get("base", "paper")).is_absolute():
        candidate = base_dir / table.get("base", "paper")
        if candidate.is_file():
            table["base"] = str(candidate)
    try:
        return StudySpec.model_validate(table)
    except ValidationError as err:
        msgs = [f"study.{'.'.join(str(p) for p in e['loc'])}: {e['msg'].removeprefix('Value error, ')}"
                for e in err.errors()]
        raise ConfigError("; ".join(msgs)) from None


def _write(rows: list[dict[str, Any]], old, path: Path) -> None:
    """``rows`` after the DataFrame ``old`` (or None) as one Parquet file at ``path``, atomically
    (the comparison's tables; a study's table is appended to, fosmc.studytable)."""
    import pandas as pd

    df = pd.DataFrame(rows)
    if old is not None:
        df = pd.concat([old, df], ignore_index=True)
    tmp = path.with_suffix(f".parquet.tmp-{os.getpid()}")
    df.to_parquet(tmp, index=False)
    os.replace(tmp, path)


@contextlib.contextmanager
def study_lock(out: Path) -> Iterator[None]:
    """Hold ``out/.lock`` (an OS file lock, released when the process ends however it ends);
    a second holder gets an OutputError naming the first one's pid."""
    import fcntl

    path = out / LOCK
    fh = open(path, "a+")
    try:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.seek(0)
            holder = fh.read().strip() or "?"
            raise OutputError(f"{out} is in use by another study (pid {holder}); wait for it to finish, or use "
                              "another --out") from None
        fh.seek(0)
        fh.truncate()
        fh.write(str(os.getpid()))
        fh.flush()
        yield
    finally:
        fh.close()


def check_identity(out: Path, spec: StudySpec, old) -> None:
    """Refuse to resume into a directory that holds another study (its table's ``study_hash``,
    or for a table written before tables carried one, the spec saved in ``study.json``); ``old``:
    the table's first rows (fosmc.studytable.head) or None."""
    want = spec_hash(spec)
    if old is None or not len(old):
        return
    if "study_hash" in old.columns:
        found = str(old["study_hash"].iloc[0])
    else:
        found = "unknown (a table without a study hash)"
        with contextlib.suppress(ValueError, OSError, ValidationError):
            found = spec_hash(StudySpec.model_validate(json.loads((out / "study.json").read_text())))
    if found != want:
        name = old["study"].iloc[0] if "study" in old.columns else "?"
        raise OutputError(f"{out} holds another study ({name!r}, spec {found}); this one is {spec.name!r} (spec "
                          f"{want}). Use another --out, or remove {out / RESULTS} and {out / 'study.json'} to start "
                          "this study there afresh")


class _Table:
    """The study's table as runs finish: the rows since the last flush (with the study's
    identity), appended as one part every FLUSH_SECONDS, or at once by ``flush(force=True)``;
    ``count``: the rows added so far; ``flushes``, ``longest_flush``: the parts written and the
    longest write (s)."""

    def __init__(self, path: Path, identity: dict[str, str]):
        self.path, self.identity = path, identity
        self.rows: list[dict[str, Any]] = []
        self.count = 0
        self.last_flush = time.monotonic()
        self.flushes, self.longest_flush = 0, 0.0

    def add(self, record) -> None:
        self.rows.append({**self.identity, **record.row()})
        self.count += 1

    def flush(self, force: bool = False) -> None:
        import pandas as pd

        if self.rows and (force or time.monotonic() - self.last_flush >= FLUSH_SECONDS):
            t0 = time.perf_counter()
            studytable.append(self.path, pd.DataFrame(self.rows))
            self.flushes, self.longest_flush = self.flushes + 1, max(self.longest_flush, time.perf_counter() - t0)
            self.rows = []
            self.last_flush = time.monotonic()


@contextlib.contextmanager
def _terminate_as_interrupt() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt here (main thread only), so a study killed politely
    flushes its table like one interrupted with Ctrl-C."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def sweep(spec: StudySpec, out: str | Path, *, workers: int | None = None, signals: bool = False,
          scheduler: str | None = None, progress: Callable[[int, int], None] | None = None,
          rebuild: bool = False, compact: bool = True) -> dict[str, Any]:
    """Run (or resume) ``spec`` into ``out``; returns counts and the table path. Runs go through
    [`fosmc.many.iter_runs`][fosmc.many.iter_runs]: local worker processes, or Dask when ``scheduler`` is
    ``"local-cluster"`` or a scheduler address. ``progress(done, todo)`` is called with 0 first,
    then as runs finish. An interrupt (KeyboardInterrupt, SIGTERM) writes every finished run to
    the table before it propagates. When the study completes, its table's parts are merged into
    one file (``compact``). The result also counts the table's ``flushes`` and gives the
    ``longest_flush`` (s)."""
    from .outdir import check_target

    out = check_target(out)
    count(spec)  # the grid's shape first (its messages name the grid)
    n_workers = workers or spec.workers or os.cpu_count() or 1
    backend = "processes" if scheduler is None else "dask"
    with executor(backend, n_workers, scheduler) as pool:
        # the checks build scenarios (numba, the compiled models): on a worker, which then runs
        # the study, so the main process never loads them (110 MB of its 260)
        pool.submit(check_values, spec).result()
        out.mkdir(parents=True, exist_ok=True)
        with study_lock(out):
            return _run_study(spec, out, pool, n_workers, scheduler=scheduler, signals=signals, progress=progress,
                              rebuild=rebuild, compact=compact)


def _run_study(spec: StudySpec, out: Path, pool, n_workers: int, *, scheduler: str | None, signals: bool,
               progress: Callable[[int, int], None] | None, rebuild: bool, compact: bool) -> dict[str, Any]:
    """sweep's work under the study's lock, on the open worker pool."""
    path = out / RESULTS
    studytable.finish_moves(path)  # a swap a kill interrupted
    done = studytable.RunIds(studytable.column_arrays(path, "run_id", rebuild=rebuild))
    check_identity(out, spec, studytable.head(path))
    total_planned = count(spec)
    base_noisy = _base_noisy(spec)
    todo = (p for p in iter_plan(spec, base_noisy) if p.run_id not in done)  # drawn as the pool asks
    identity = {"study": spec.name, "study_hash": spec_hash(spec)}
    tmp = out / f"study.json.tmp-{os.getpid()}"
    tmp.write_text(json.dumps({**identity, "spec_hash": identity["study_hash"],
                               "spec": spec.model_dump(mode="json")}, indent=2))
    os.replace(tmp, out / "study.json")
    table = _Table(path, identity)
    total = total_planned - len(done)
    if progress is not None:
        progress(0, total)
    t0 = time.perf_counter()
    jobs = (Job(base=spec.base, overrides=p.overrides, key=p.run_id) for p in todo)
    runs = iter_runs(jobs, backend="processes" if scheduler is None else "dask", workers=n_workers,
                     scheduler=scheduler, save_dir=str(out / "signals") if signals else None, poll=FLUSH_SECONDS,
                     pool=pool)
    try:
        with _terminate_as_interrupt():
            try:
                for record in runs:
                    if record is not None:
                        table.add(record)
                        if progress is not None:
                            progress(table.count, total)
                    table.flush(force=table.count == total)
            except KeyboardInterrupt:  # it came while a record was handled: collect what finished
                for record in drain_after_interrupt(runs):
                    table.add(record)
                raise
    finally:
        table.flush(force=True)  # an interrupt or an error: keep every run that finished
    if compact:
        studytable.compact(path)
    finished = table.count
    status: collections.Counter = collections.Counter()
    for chunk in studytable.column_parts(path, "status"):  # one part at a time: 10^6 rows are 60 MB as a list
        status.update(chunk)
    return {"path": str(path), "backend": scheduler or "processes", "planned": total_planned,
            "skipped": total_planned - total, "ran": finished,
            "status": {str(k): int(v) for k, v in status.items()}, "wall_time": time.perf_counter() - t0,
            "flushes": table.flushes, "longest_flush": table.longest_flush}
