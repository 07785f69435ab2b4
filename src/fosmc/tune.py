"""Gain tuning with Optuna: search the controller gains of a config within the admissible
ranges of its law for a user-chosen objective, resumable through Optuna's SQLite storage.

    objective = sum of per-joint RMS errors + effort * mean RMS torque + chattering * mean chattering index

With an effort budget (``Objective.chattering_budget``, ``--effort-budget``, N m/s) a trial whose
chattering index exceeds it (the largest joint's, averaged over the draws) is infeasible: it is
recorded as pruned, with its Σ RMS and chattering kept (``trials.csv``), and never wins. Runs
that end within ``metrics.transient`` have no chattering index and are not checked.

Robust tuning (``Robustness(draws=N)``) scores each trial over N seeded uncertainty draws of
the config's ``[uncertainty]`` half-widths (draw i sets ``uncertainty.seed`` to
``TUNING_SEED_BASE + i``; evaluations, ``fosmc compare``, use seeds below it, so gains are never
scored on the draws they were tuned on) and aggregates the draws that converged by their mean,
their worst value, or their CVaR (the mean of the worst ``cvar_alpha`` share); a trial whose
diverged share exceeds ``max_diverged`` is rejected. The draws of a trial run on ``workers``
threads (the compiled loop releases the GIL); without draws, ``workers`` trials run at once.
The torque budget is the config's: runs apply its ``[actuator]`` limits.

A run that diverges (or whose gains are rejected) is recorded as a pruned trial and never wins;
step-size warnings are silenced during the search (weight the chattering index to penalise
ringing gains).
``tune`` writes ``OUT/best.toml`` (the base config with the best gains: run it with ``fosmc run``),
``OUT/tune.json`` (the objective and robustness the value was scored with: ``score`` on
best.toml with them gives it back), ``OUT/trials.csv`` and keeps the study in ``OUT/tune.db``;
running the same command again adds trials to the same study.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable

from .config import Config
from .errors import ConfigError, OutputError, StepSizeWarning

TUNING_SEED_BASE = 1_000_000
AGGREGATES = ("mean", "worst", "cvar")


def law_space(kind: str) -> tuple[dict[str, tuple[float, float, bool]], tuple[str, ...]]:
    """(search space, gains tuned by default) of the law ``kind``: the class attributes
    ``search_space`` ({key: (low, high, log)}, inside the ranges the law accepts) and
    ``tuned_by_default`` that every law declares in its module."""
    from .controllers import registry

    law = registry.get(kind)
    space = getattr(law, "search_space", None)
    if not space:
        raise ConfigError(f"tune: controller.kind = {kind!r} declares no search space (give its class the "
                          "attributes search_space = {{key: (low, high, log)}} and tuned_by_default)")
    return dict(space), tuple(getattr(law, "tuned_by_default", ()) or space)


@dataclass(frozen=True)
class Robustness:
    """How a trial is scored against uncertainty (module docstring). draws = 0: the config as
    it is."""

    draws: int = 0
    aggregate: str = "mean"
    cvar_alpha: float = 0.2
    max_diverged: float = 0.0

    def __post_init__(self) -> None:
        if not (isinstance(self.draws, int) and not isinstance(self.draws, bool) and self.draws >= 0):
            raise ConfigError(f"tune --draws = {self.draws!r} is out of range: must be an integer >= 0")
        if self.aggregate not in AGGREGATES:
            raise ConfigError(f"tune --objective = {self.aggregate!r}: must be one of {list(AGGREGATES)}")
        if not 0.0 < self.cvar_alpha <= 1.0:
            raise ConfigError(f"tune --cvar-alpha = {self.cvar_alpha!r} is out of range: must satisfy 0 < alpha <= 1")
        if not 0.0 <= self.max_diverged < 1.0:
            raise ConfigError(f"tune --max-diverged = {self.max_diverged!r} is out of range: must satisfy 0 <= F < 1")

    def seeds(self) -> list[int]:
        return [TUNING_SEED_BASE + i for i in range(self.draws)]

    def combine(self, values: list[float]) -> float:
        v = sorted(values)
        if self.aggregate == "mean":
            return sum(v) / len(v)
        if self.aggregate == "worst":
            return v[-1]
        tail = v[len(v) - max(1, math.ceil(self.cvar_alpha * len(v))):]
        return sum(tail) / len(tail)


@dataclass(frozen=True)
class Objective:
    effort: float = 0.0
    chattering: float = 0.0
    chattering_budget: float | None = None  # N m/s; None: no budget

    def __post_init__(self) -> None:
        for name in ("effort", "chattering"):
            v = getattr(self, name)
            if not (v >= 0 and math.isfinite(v)):
                raise ConfigError(f"tune --{name} = {v!r} is out of range: must be a finite weight >= 0")
        b = self.chattering_budget
        if b is not None and not (isinstance(b, (int, float)) and b > 0 and math.isfinite(b)):
            raise ConfigError(f"--effort-budget = {b!r} is out of range: must be a chattering index > 0 (N m/s)")

    def over_budget(self, chattering: float) -> str | None:
        """Why a trial of this chattering index is infeasible (None: it is within the budget)."""
        if self.chattering_budget is None or not chattering > self.chattering_budget:  # NaN: not measured
            return None
        return (f"chattering index {chattering:.4g} N m/s is over the effort budget {self.chattering_budget:g} N m/s")

    def value(self, summary: dict[str, Any]) -> float:
        chat = [c for c in summary["chattering"] if c is not None]
        return (summary["sum_rms"] + self.effort * sum(summary["tau_rms"]) / len(summary["tau_rms"])
                + self.chattering * (sum(chat) / len(chat) if chat else 0.0))


def check_space(params: list[str], ranges: dict[str, tuple[float, float]], kind: str = "afoifxtsm"
                ) -> dict[str, tuple[float, float, bool]]:
    """The search space for ``params`` of the law ``kind`` with user ``ranges``, each end checked
    against the law's admissible range."""
    from .controllers import registry
    from .controllers.keys import ControllerKeys

    known, _ = law_space(kind)
    unknown = [p for p in [*params, *ranges] if p not in known]
    if unknown:
        raise ConfigError(f"tune --param/--range: unknown gain(s) {unknown} of controller.kind = {kind!r}; "
                          f"tunable: {sorted(known)}")
    untuned = [p for p in ranges if p not in params]
    if untuned:
        raise ConfigError(f"tune --range {untuned[0]}: {untuned[0]} is not tuned (tuned: {', '.join(params)}); add "
                          f"--param {untuned[0]}")
    law = registry.get(kind)
    space = {}
    for p in params:
        lo, hi, log = known[p]
        if p in ranges:
            lo, hi = ranges[p]
            if not lo < hi:
                raise ConfigError(f"tune --range {p}: low {lo} must be below high {hi}")
            for v in (lo, hi):  # both ends must be admissible gains
                try:
                    law.from_config(ControllerKeys({p: v}))
                except Exception as e:
                    raise ConfigError(f"tune --range {p}={lo},{hi}: {e}") from None
        space[p] = (lo, hi, log and lo > 0)
    return space


def check_draws(base: Config, robust: Robustness) -> None:
    u = base.uncertainty
    if robust.draws and not (u.mass > 0 or u.inertia > 0 or u.com > 0):
        raise ConfigError("tune --draws needs an uncertainty to draw from: [uncertainty] mass, inertia or com > 0 in "
                          "the config (e.g. --set uncertainty.mass=0.3 --set uncertainty.inertia=0.3)")


def score(base: Config, objective: Objective | None = None, robust: Robustness | None = None, *, overrides=None,
          workers: int = 1) -> tuple[float | None, dict[str, Any]]:
    """(objective value, details) of ``base`` with ``overrides``, scored as ``tune`` scores a trial;
    the value is None when the gains are rejected (details["reason"] says why)."""
    from .many import Job, execute, run_many

    objective = objective or Objective()
    robust = robust or Robustness()
    overrides = dict(overrides or {})
    if not robust.draws:
        records = [execute(Job(config=base, overrides=overrides), catch_warnings=False)]
    else:
        jobs = [Job(config=base, overrides={**overrides, "uncertainty.seed": seed}) for seed in robust.seeds()]
        records = run_many(jobs, backend="threads" if workers > 1 else "serial", workers=workers, logging="metrics")
    ok = [r for r in records if r.status == "ok"]
    diverged = len(records) - len(ok)
    details: dict[str, Any] = {"diverged": diverged, "draws": len(records)}
    if not robust.draws and diverged:
        return None, {**details, "reason": records[0].message}
    if diverged > robust.max_diverged * len(records) or not ok:
        first = next(r for r in records if r.status != "ok")
        details["reason"] = (f"{diverged} of {len(records)} draws failed (allowed: {robust.max_diverged:g} of them); "
                             f"first: {first.message}")
        return None, details
    details["sum_rms"] = sum(r.summary["sum_rms"] for r in ok) / len(ok)
    details["chattering"] = sum(worst_joint(r.summary["chattering"]) for r in ok) / len(ok)
    reason = objective.over_budget(details["chattering"])  # NaN (runs within metrics.transient): not measured
    if reason is not None:
        details["reason"] = reason
        return None, details
    return robust.combine([objective.value(r.summary) for r in ok]), details


def worst_joint(values) -> float:
    """The largest joint's chattering index (NaN when the run ended within metrics.transient)."""
    measured = [v for v in values if v is not None]
    return max(measured) if measured else math.nan


def tune(base: Config, out: str | Path, *, trials: int, params: list[str] | None = None,
         ranges: dict[str, tuple[float, float]] | None = None, objective: Objective = Objective(),
         robust: Robustness = Robustness(), seed: int = 0, workers: int = 1,
         progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """Add ``trials`` trials to the study in ``out/tune.db`` and write best.toml, tune.json and
    trials.csv."""
    import optuna

    from .outdir import check_target, is_empty

    if not (isinstance(trials, int) and trials >= 1):
        raise ConfigError(f"tune --trials = {trials!r} is out of range: must be an integer >= 1")
    if not (isinstance(workers, int) and workers >= 1):
        raise ConfigError(f"tune --workers = {workers!r} is out of range: must be an integer >= 1")
    kind = base.controller.kind
    space = check_space(list(params or law_space(kind)[1]), ranges or {}, kind)
    check_draws(base, robust)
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
    scoring = {"objective": asdict(objective), "robustness": asdict(robust)}
    held_scoring = study.user_attrs.get("scoring", {"objective": asdict(Objective()), "robustness": asdict(Robustness())}
                                        if study.trials else None)
    if held_scoring is not None and held_scoring != scoring:
        raise OutputError(f"{db} was scored with {held_scoring}, this run asks for {scoring}; use another --out")
    if held is None:
        study.set_user_attr("config_hash", config_hash)
        study.set_user_attr("scoring", scoring)
    done = [0]

    def evaluate(trial: optuna.Trial) -> float:
        gains = {p: trial.suggest_float(p, lo, hi, log=log) for p, (lo, hi, log) in space.items()}
        value, details = score(base, objective, robust, overrides={f"controller.{k}": v for k, v in gains.items()},
                               workers=workers if robust.draws else 1)
        done[0] += 1
        if progress is not None:
            progress(done[0], trials)
        trial.set_user_attr("diverged", details["diverged"])
        for key in ("sum_rms", "chattering"):  # kept for an infeasible trial too (the Pareto figure's points)
            if key in details:
                trial.set_user_attr(key, details[key])
        if value is None:
            trial.set_user_attr("failure", details["reason"])
            raise optuna.TrialPruned(details["reason"])
        return value

    with warnings.catch_warnings():
        # the search visits gains where the sampled loop rings by design: such trials are scored
        # (or pruned when they diverge), so the step-size warning would only be noise here
        warnings.simplefilter("ignore", StepSizeWarning)
        study.optimize(evaluate, n_trials=trials, n_jobs=1 if robust.draws else workers)
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    _atomic_write(out / "trials.csv", study.trials_dataframe().to_csv(index=False))
    if not complete:
        within = "" if objective.chattering_budget is None else f" within the effort budget ({objective.chattering_budget:g} N m/s)"
        raise ConfigError(f"tune: none of the {len(study.trials)} trials converged{within}; narrow the ranges")
    best = study.best_trial
    best_cfg = base.with_overrides({f"controller.{k}": v for k, v in best.params.items()})
    best_cfg = best_cfg.with_overrides({"name": f"{base.name}-tuned",
                                        "description": f"gains tuned by fosmc tune (objective {best.value:.6g})"})
    _atomic_write(out / "best.toml", best_cfg.to_toml())
    _atomic_write(out / "tune.json", json.dumps({**scoring, "tuning_seeds": robust.seeds(), "best_value": best.value,
                                                 "best_params": best.params, "kind": kind}, indent=2))
    return {"best_value": best.value, "best_params": best.params, "trials": len(study.trials),
            "complete": len(complete), "pruned": len(study.trials) - len(complete), "best_config": str(out / "best.toml")}


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)
