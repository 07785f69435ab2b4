"""Gain tuning with Optuna: search the controller gains of a config within the paper's admissible
ranges for a user-chosen objective, resumable through Optuna's SQLite storage.

    objective = sum of per-joint RMS errors + effort * mean RMS torque + chattering * mean chattering index

A run that diverges (or whose gains are rejected) is recorded as a pruned trial and never wins;
step-size warnings are silenced during the search (weight the chattering index to penalise
ringing gains).
``tune`` writes ``OUT/best.toml`` (the base config with the best gains: run it with ``fosmc run``),
``OUT/trials.csv`` and keeps the study in ``OUT/tune.db``; running the same command again adds
trials to the same study.
"""

from __future__ import annotations

import hashlib
import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from .config import Config
from .errors import ConfigError, OutputError, StepSizeWarning

# name: (low, high, log) -- inside the open ranges the proofs need (controllers/gains.py)
SEARCH_SPACE: dict[str, tuple[float, float, bool]] = {
    "sigma1": (0.5, 50.0, True), "sigma2": (2.5, 250.0, True), "sigma3": (0.05, 1.0, True),
    "sigma4": (1.0, 100.0, True), "sigma5": (10.0, 1000.0, True), "mu1": (1.0, 100.0, True),
    "mu2": (1.0, 100.0, True), "alpha1": (0.5, 0.99, False), "alpha2": (1.01, 1.5, False),
    "beta": (0.5, 0.999, False), "mu11": (0.5, 0.99, False), "mu22": (1.01, 1.5, False),
    "gamma1": (0.1, 0.95, False), "gamma2": (1.01, 1.5, False),
}
DEFAULT_PARAMS = ("sigma3", "sigma4", "sigma5", "mu1", "mu2")


@dataclass(frozen=True)
class Objective:
    effort: float = 0.0
    chattering: float = 0.0

    def __post_init__(self) -> None:
        for name in ("effort", "chattering"):
            v = getattr(self, name)
            if not (v >= 0 and math.isfinite(v)):
                raise ConfigError(f"tune --{name} = {v!r} is out of range: must be a finite weight >= 0")

    def value(self, summary: dict[str, Any]) -> float:
        chat = [c for c in summary["chattering"] if c is not None]
        return (summary["sum_rms"] + self.effort * sum(summary["tau_rms"]) / len(summary["tau_rms"])
                + self.chattering * (sum(chat) / len(chat) if chat else 0.0))


def check_space(params: list[str], ranges: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float, bool]]:
    """The search space for ``params`` with user ``ranges``, each checked against the admissible range."""
    from .controllers.integral_surface import SurfaceGains

    unknown = [p for p in [*params, *ranges] if p not in SEARCH_SPACE]
    if unknown:
        raise ConfigError(f"tune --param/--range: unknown gain(s) {unknown}; tunable: {sorted(SEARCH_SPACE)}")
    untuned = [p for p in ranges if p not in params]
    if untuned:
        raise ConfigError(f"tune --range {untuned[0]}: {untuned[0]} is not tuned (tuned: {', '.join(params)}); add "
                          f"--param {untuned[0]}")
    space = {}
    for p in params:
        lo, hi, log = SEARCH_SPACE[p]
        if p in ranges:
            lo, hi = ranges[p]
            if not lo < hi:
                raise ConfigError(f"tune --range {p}: low {lo} must be below high {hi}")
            for v in (lo, hi):  # both ends must be admissible gains
                try:
                    SurfaceGains(**{p: v})
                except Exception as e:
                    raise ConfigError(f"tune --range {p}={lo},{hi}: {e}") from None
        space[p] = (lo, hi, log and lo > 0)
    return space


def tune(base: Config, out: str | Path, *, trials: int, params: list[str] | None = None,
         ranges: dict[str, tuple[float, float]] | None = None, objective: Objective = Objective(),
         seed: int = 0, workers: int = 1, progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """Add ``trials`` trials to the study in ``out/tune.db`` and write best.toml and trials.csv."""
    import optuna

    from .many import Job, execute

    from .outdir import check_target, is_empty

    if not (isinstance(trials, int) and trials >= 1):
        raise ConfigError(f"tune --trials = {trials!r} is out of range: must be an integer >= 1")
    if not (isinstance(workers, int) and workers >= 1):
        raise ConfigError(f"tune --workers = {workers!r} is out of range: must be an integer >= 1")
    space = check_space(list(params or DEFAULT_PARAMS), ranges or {})
    out = check_target(out)
    db = out / "tune.db"
    if not db.is_file() and not is_empty(out):
        raise OutputError(f"--out = {str(out)!r} holds other files and no tune.db; choose an empty or new directory")
    out.mkdir(parents=True, exist_ok=True)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    config_hash = hashlib.sha1(base.to_toml().encode()).hexdigest()[:12]
    study = optuna.create_study(study_name=f"fosmc-{base.name}", storage=f"sqlite:///{db}",
                                load_if_exists=True, direction="minimize",
                                sampler=optuna.samplers.TPESampler(seed=seed))
    held = study.user_attrs.get("config_hash")
    if held is None and study.trials:
        held = "unknown"
    if held is not None and held != config_hash:
        raise OutputError(f"{db} holds the tuning of another config (hash {held}, this one {config_hash}); use "
                          "another --out, or remove tune.db to start afresh")
    if held is None:
        study.set_user_attr("config_hash", config_hash)
    done = [0]

    def evaluate(trial: optuna.Trial) -> float:
        gains = {p: trial.suggest_float(p, lo, hi, log=log) for p, (lo, hi, log) in space.items()}
        job = Job(config=base, overrides={f"controller.{k}": v for k, v in gains.items()})
        record = execute(job, catch_warnings=False)  # trials run on threads: warnings stay process-wide
        done[0] += 1
        if progress is not None:
            progress(done[0], trials)
        if record.status != "ok":
            trial.set_user_attr("failure", record.message)
            raise optuna.TrialPruned(record.message)
        trial.set_user_attr("sum_rms", record.summary["sum_rms"])
        return objective.value(record.summary)

    with warnings.catch_warnings():
        # the search visits gains where the sampled loop rings by design: such trials are scored
        # (or pruned when they diverge), so the step-size warning would only be noise here
        warnings.simplefilter("ignore", StepSizeWarning)
        study.optimize(evaluate, n_trials=trials, n_jobs=workers)
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    _atomic_write(out / "trials.csv", study.trials_dataframe().to_csv(index=False))
    if not complete:
        raise ConfigError(f"tune: none of the {len(study.trials)} trials converged; narrow the ranges")
    best = study.best_trial
    best_cfg = base.with_overrides({f"controller.{k}": v for k, v in best.params.items()})
    best_cfg = best_cfg.with_overrides({"name": f"{base.name}-tuned",
                                        "description": f"gains tuned by fosmc tune (objective {best.value:.6g})"})
    _atomic_write(out / "best.toml", best_cfg.to_toml())
    return {"best_value": best.value, "best_params": best.params, "trials": len(study.trials),
            "complete": len(complete), "pruned": len(study.trials) - len(complete), "best_config": str(out / "best.toml")}


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)
