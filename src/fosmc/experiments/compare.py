"""``fosmc compare``: every law tuned with the same budget, then evaluated on one scenario matrix.

Fairness, as built here:

* **Same tuning budget.** Each entry (a law in one discretisation) is tuned by ``fosmc tune``
  with the same trial count, objective (Σ RMS), robustness (``draws`` seeded uncertainty draws,
  no divergence allowed) and sampler seed, over its law's default gains (its class's ``tuned_by_default``),
  with ±30 % mass and inertia, twice (``TUNING``): on the paper's ideal loop with one limit on
  control activity for all (``TUNING_TORQUE_LIMIT`` N·m; laws that read the actuator project
  onto it, the others are clipped by the loop), and on the ``hardware`` loop under its own
  40 N·m. A scenario is run with the gains tuned on the loop it is built on
  (``ComparisonScenario.tuned_on``). On ``hardware`` the laws that have a reference governor (the
  implicit fractional laws) also tune its authority ``governor_acceleration``
  (``fosmc.controllers.implicit.GOVERNOR_RANGE``): the governor is
  part of what such a law brings to a torque-limited arm, and the hardware config's value was
  chosen for Table 1's gains, not for tuned ones.
* **Disjoint seeds.** Tuning draws use uncertainty seeds from ``fosmc.tune.TUNING_SEED_BASE`` up;
  evaluation draws use seeds 0, 1, ... (and their own initial errors and noise seeds), so no law
  is judged on the draws it was tuned on.
* **One control-activity budget on the real loop.** On ``hardware`` every entry is tuned under
  the same effort budget (``effort_budget``, default ``DEFAULT_EFFORT_BUDGET`` N·m/s): a trial
  whose chattering index (its worst joint's, averaged over the draws) exceeds it is infeasible.
  The estimator is the scenario's (``hardware``'s ``[estimator]``), shared by every law. On the
  real-loop scenarios the leaderboard ranks on accuracy among the entries whose evaluated
  chattering (median over the draws of the worst joint's) is within the budget, and
  ``pareto-hardware.png`` draws every tuning trial's Σ RMS against its chattering, the
  non-dominated front marked.
* **One scenario matrix** (``SCENARIOS``): the paper's ideal loop, the ``hardware`` loop, a
  ±30 % mass/inertia + payload Monte Carlo on both, initial errors up to ±3 rad, 500 Hz control,
  measurement noise. Every entry runs every scenario with the same draws.

Resumable: tuning lives in ``OUT/tuning/<entry>/tune.db`` (only the missing trials are added)
and evaluated runs in ``OUT/runs.parquet`` (a run already there is not run again); the
leaderboard files are rewritten from them at the end.
"""

from __future__ import annotations

import json
import math
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..errors import ConfigError, ConfigWarning, OutputError, StepSizeWarning
from .text import number

TUNING_TORQUE_LIMIT = 200.0
DEFAULT_EFFORT_BUDGET = 1000.0  # N m/s: the chattering index a real-loop trial may reach
TUNED = "tuned"  # in an entry's declaration: the gains it tunes, when not its law's tuned_by_default


def _declared() -> dict[str, tuple[str, dict[str, Any]]]:
    """label -> (law kind, the entry's declaration) of every known law's ``compare_entries``."""
    from ..controllers import registry
    from ..controllers.law import own_attribute

    out: dict[str, tuple[str, dict[str, Any]]] = {}
    for kind in registry.kinds():
        for label, declared in own_attribute(registry.get(kind), "compare_entries", {}).items():
            if label in out:
                raise ConfigError(f"compare: the entry {label!r} is declared by two laws")
            out[label] = (kind, dict(declared))
    return out


def all_entries() -> dict[str, dict[str, Any]]:
    """The leaderboard's entries, label -> controller overrides: every known law's
    ``compare_entries`` (declared in its module), in registry order."""
    return {label: {"controller.kind": kind, **{k: v for k, v in d.items() if k != TUNED}}
            for label, (kind, d) in _declared().items()}


def tuned_gains(name: str) -> list[str]:
    """The gains the entry ``name`` tunes: its declaration's ``tuned``, else its law's
    ``tuned_by_default``."""
    from ..tune import law_space

    kind, declared = _declared()[name]
    return list(declared.get(TUNED) or law_space(kind)[1])


_MC = {"uncertainty.mass": 0.3, "uncertainty.inertia": 0.3, "uncertainty.payload_com": [1.0, 0.0, 0.0]}


@dataclass(frozen=True)
class TuningBase:
    """Where an entry is tuned: a built-in config and what changes for tuning."""

    config: str
    overrides: dict


TUNING = {
    "ideal": TuningBase("paper", {"actuator.torque_limit": TUNING_TORQUE_LIMIT}),
    "hardware": TuningBase("hardware", {}),
}


@dataclass(frozen=True)
class ComparisonScenario:
    """One column of the matrix: a built-in config, fixed overrides, how draw i differs, and
    which tuning's gains it runs with."""

    name: str
    base: str
    overrides: dict
    draws: bool  # False: one deterministic run
    tuned_on: str = "ideal"

    def draw(self, i: int) -> dict[str, Any]:
        """The overrides of evaluation draw i (seeds below the tuning seeds)."""
        if not self.draws:
            return {}
        rng = np.random.default_rng([20261218, i])
        if self.name.endswith("-mc"):
            return {"uncertainty.seed": i, "uncertainty.payload_mass": float(rng.uniform(0.0, 0.5))}
        if self.name == "initial":
            return {"initial.q0": [float(v) for v in np.array([0.5, 2.0]) + rng.uniform(-3.0, 3.0, 2)]}
        if self.name == "noise":
            return {"sim.noise_seed": i}
        raise ValueError(self.name)


SCENARIOS = (
    ComparisonScenario("paper", "paper", {}, False),
    ComparisonScenario("hardware", "hardware", {}, False, "hardware"),
    ComparisonScenario("paper-mc", "paper", _MC, True),
    ComparisonScenario("hardware-mc", "hardware", _MC, True, "hardware"),
    ComparisonScenario("initial", "paper", {}, True),
    ComparisonScenario("500hz", "paper", {"sim.control_dt": 2e-3}, False),
    ComparisonScenario("noise", "paper", {"sensor.noise_q": 1e-4, "sensor.noise_dq": 1e-3}, True),
)


@dataclass(frozen=True)
class Budget:
    trials: int
    draws: int  # tuning draws per trial
    eval_draws: int  # evaluation draws per scenario with draws
    t_tune: float
    t_eval: float


QUICK = Budget(trials=3, draws=2, eval_draws=4, t_tune=2.0, t_eval=5.0)
FULL = Budget(trials=30, draws=8, eval_draws=40, t_tune=5.0, t_eval=10.0)


def _entry_slug(name: str) -> str:
    return "".join(c if c.isalnum() else "-" for c in name.lower()).strip("-").replace("--", "-")


def _tuning_dir(out: Path, name: str, tuning: str) -> Path:
    return out / "tuning" / tuning / _entry_slug(name)


def _governed(name: str, tuning: str) -> bool:
    """Whether the entry's law has a reference governor that this tuning searches."""
    from ..controllers import registry

    over = all_entries()[name]
    return (tuning == "hardware" and over.get("controller.discretization") == "implicit"
            and "governor_acceleration" in registry.law_keys(over["controller.kind"]).keys)


def real_loop(tuning: str) -> bool:
    """Whether a tuning (and the scenarios that run its gains) is a real loop, where the effort
    budget holds."""
    return tuning == "hardware"


def tune_entry(name: str, tuning: str, out: Path, budget: Budget, workers: int,
               effort_budget: float = DEFAULT_EFFORT_BUDGET) -> dict[str, Any]:
    """The entry's gains (controller overrides) tuned on ``TUNING[tuning]``, running only the
    trials not yet in its study (under ``effort_budget`` on a real loop)."""
    import optuna

    from ..config import load_config
    from ..tune import Objective, Robustness, tune

    where = TUNING[tuning]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)  # hardware's implicit keys, on explicit laws
        base = load_config(where.config, {**all_entries()[name], **_MC, **where.overrides, "sim.t_final": budget.t_tune,
                                          "name": f"compare-{_entry_slug(name)}-{tuning}"})
    params = tuned_gains(name) + (["governor_acceleration"] if _governed(name, tuning) else [])
    target = _tuning_dir(out, name, tuning)
    done = 0
    if (target / "tune.db").is_file():
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        study = optuna.load_study(study_name=f"fosmc-{base.name}", storage=f"sqlite:///{target / 'tune.db'}")
        done = len(study.trials)
    robust = Robustness(draws=budget.draws)
    objective = Objective(chattering_budget=effort_budget if real_loop(tuning) else None)
    if done < budget.trials:
        best = tune(base, target, trials=budget.trials - done, params=params, objective=objective, robust=robust,
                    seed=0, workers=workers)["best_params"]
    elif (target / "tune.json").is_file():
        best = json.loads((target / "tune.json").read_text())["best_params"]
    else:  # every trial ran but none converged (or the files were not written): as tune says it
        complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
        if not complete:
            raise ConfigError(f"tune: none of the {done} trials converged; narrow the ranges")
        best = study.best_trial.params
    return {f"controller.{k}": v for k, v in best.items()}


def _run_id(entry: str, scenario: str, i: int) -> str:
    return f"{_entry_slug(entry)}/{scenario}/{i}"


def jobs_for(entries: dict[str, dict[str, dict]], budget: Budget) -> list:
    """Every evaluation run: (run_id, entry, scenario, draw, Job); ``entries`` maps an entry to
    its gains per tuning."""
    from ..config import load_config
    from ..many import Job

    known = all_entries()
    out = []
    for entry, tuned in entries.items():
        for sc in SCENARIOS:
            for i in range(budget.eval_draws if sc.draws else 1):
                over = {**known[entry], **tuned[sc.tuned_on], **sc.overrides, **sc.draw(i), "sim.t_final": budget.t_eval}
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", ConfigWarning)  # hardware's implicit keys, on explicit laws
                    cfg = load_config(sc.base, over)
                out.append((_run_id(entry, sc.name, i), entry, sc.name, i, Job(config=cfg, key=_run_id(entry, sc.name, i))))
    return out


def _row(run_id, entry, scenario, i, rec) -> dict[str, Any]:
    from ..tune import worst_joint  # the budget's reading of a summary, in tuning and here alike

    s = rec.summary or {}

    def mean_of(key):
        v = [x for x in s.get(key) or [] if x is not None]
        return float(np.mean(v)) if v else math.nan

    settle = s.get("settling_time") or []
    return {"run_id": run_id, "entry": entry, "scenario": scenario, "draw": i, "status": rec.status,
            "message": rec.message or "", "sum_rms": float(s.get("sum_rms", math.nan)) if rec.status == "ok" else math.nan,
            "settling_time": (max(settle) if settle and all(x is not None for x in settle) else math.nan),
            "tau_peak": float(max(s.get("tau_peak") or [math.nan])), "tau_rms": mean_of("tau_rms"),
            "chattering": mean_of("chattering"), "saturation_fraction": mean_of("saturation_fraction"),
            "chattering_max": worst_joint(s.get("chattering") or [])}


def compare(out: str | Path, *, quick: bool = False, workers: int = 2, backend: str = "threads",
            scheduler: str | None = None, progress: Callable[[str, int, int], None] | None = None,
            budget: Budget | None = None, entries: list[str] | None = None,
            effort_budget: float = DEFAULT_EFFORT_BUDGET) -> dict[str, Any]:
    """Tune every entry (or those named in ``entries``), run the matrix, write the leaderboard
    (module docstring). ``budget`` replaces QUICK / FULL; ``effort_budget`` (N·m/s) bounds the
    chattering index on the real loop."""
    import pandas as pd

    from ..many import drain_after_interrupt, iter_runs
    from ..outdir import check_target
    from ..sweep import _terminate_as_interrupt

    t0 = time.perf_counter()
    budget = budget or (QUICK if quick else FULL)
    if not (isinstance(effort_budget, (int, float)) and 0 < effort_budget < math.inf):
        raise ConfigError(f"compare --effort-budget = {effort_budget!r} is out of range: must be a chattering index "
                          "> 0 (N m/s)")
    known = all_entries()
    names = list(entries or known)
    unknown = [e for e in names if e not in known]
    if unknown:
        raise ConfigError(f"compare: unknown entries {unknown}; known: {list(known)}")
    out = check_target(out)
    marker = out / "compare.json"
    settings = {"budget": budget.__dict__, "entries": {e: known[e] for e in names},
                "scenarios": {s.name: s.tuned_on for s in SCENARIOS},
                "tuning": {k: v.__dict__ for k, v in TUNING.items()}, "effort_budget": float(effort_budget)}
    if marker.is_file():
        if json.loads(marker.read_text()) != json.loads(json.dumps(settings)):
            raise OutputError(f"{out} holds a comparison with other settings ({marker}); use another --out")
    elif out.exists() and any(out.iterdir()):
        raise OutputError(f"--out = {str(out)!r} holds other files and no compare.json; choose an empty or new directory")
    out.mkdir(parents=True, exist_ok=True)
    marker.write_text(json.dumps(settings, indent=2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StepSizeWarning)
        warnings.simplefilter("ignore", ConfigWarning)
        gains: dict[str, dict[str, dict]] = {name: {} for name in names}
        tasks = [(name, tuning) for tuning in TUNING for name in names]
        for k, (name, tuning) in enumerate(tasks):
            if progress is not None:
                progress("tuning", k, len(tasks))
            try:
                gains[name][tuning] = tune_entry(name, tuning, out, budget, workers, effort_budget)
            except ConfigError as e:  # no trial converged: the law runs with its defaults, and says so
                gains[name][tuning] = {}
                _tuning_dir(out, name, tuning).mkdir(parents=True, exist_ok=True)
                (_tuning_dir(out, name, tuning) / "FAILED.txt").write_text(str(e) + "\n")
        if progress is not None:
            progress("tuning", len(tasks), len(tasks))
        _write_gains(out, gains, budget)
        table_path = out / "runs.parquet"
        rows = pd.read_parquet(table_path).to_dict("records") if table_path.is_file() else []
        have = {r["run_id"] for r in rows}
        todo = [j for j in jobs_for(gains, budget) if j[0] not in have]
        meta = {j[0]: j[:4] for j in todo}
        total, last = len(todo), time.monotonic()
        runs = iter_runs([j[4] for j in todo], backend=backend, workers=workers, scheduler=scheduler)
        try:
            with _terminate_as_interrupt():
                try:
                    for rec in runs:
                        rows.append(_row(*meta[rec.key], rec))
                        if progress is not None:
                            progress("runs", len(rows) - len(have), total)
                        if time.monotonic() - last > 5.0:  # what a kill -9 would keep
                            _write_table(rows, table_path)
                            last = time.monotonic()
                except KeyboardInterrupt:  # Ctrl-C or SIGTERM while a record was handled: collect what finished
                    rows.extend(_row(*meta[rec.key], rec) for rec in drain_after_interrupt(runs))
                    raise
        finally:  # an interrupt or an error: every finished run is kept
            _write_table(rows, table_path)
    runs = pd.read_parquet(table_path)
    board = leaderboard(runs, effort_budget)
    board.to_csv(out / "leaderboard.csv", index=False)
    board.to_parquet(out / "leaderboard.parquet", index=False)
    pairs = pair_tests(runs)
    pairs.to_csv(out / "pairs.csv", index=False)
    figure(board, out / "leaderboard.png")
    for tuning in TUNING:
        if real_loop(tuning):
            pareto_figure(tuning_trials(out, names, tuning), board, tuning, effort_budget, out / f"pareto-{tuning}.png")
    wall = time.perf_counter() - t0
    (out / "leaderboard.md").write_text(report(board, pairs, budget, wall, quick, effort_budget))
    return {"leaderboard": str(out / "leaderboard.md"), "runs": len(runs), "new_runs": total, "wall_time": wall,
            "entries": len(names)}


def _write_table(rows, path: Path) -> None:
    from ..sweep import _write  # a study's atomic table write

    _write(rows, None, path)


def gains_file(out: Path, name: str, tuning: str) -> Path:
    """gains/<entry>.toml (tuned on the ideal loop, a paper config) or gains/<entry>-hardware.toml."""
    return out / "gains" / (_entry_slug(name) + ("" if tuning == "ideal" else f"-{tuning}") + ".toml")


def _write_gains(out: Path, gains: dict[str, dict[str, dict]], budget: Budget) -> None:
    """The config each entry's scenarios run, per tuning (run one with fosmc run)."""
    from ..config import load_config, resolve_controller
    from ..controllers.registry import all_keys
    from ..tune import _atomic_write

    (out / "gains").mkdir(exist_ok=True)
    known = all_entries()
    for name, tuned in gains.items():
        for tuning, g in tuned.items():
            over = {**known[name], **g, "name": f"compare-{_entry_slug(name)}-{tuning}",
                    "description": f"{name}, tuned by fosmc compare on the {tuning} loop ({budget.trials} trials, "
                                   f"{budget.draws} draws)"}
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConfigWarning)
                cfg = load_config(TUNING[tuning].config, over)
            # the base's keys of another law (hardware's implicit AFoIFxTSM keys) back to their
            # defaults, so that the file runs without a warning
            _, unread = resolve_controller(cfg.controller.model_dump(), warn=False)
            cfg = load_config(TUNING[tuning].config, {**over, **{f"controller.{k}": all_keys()[k] for k in unread}})
            _atomic_write(gains_file(out, name, tuning), cfg.to_toml())


def leaderboard(runs, effort_budget: float = DEFAULT_EFFORT_BUDGET) -> Any:
    """One row per entry and scenario: median and worst Σ RMS, median settling time, peak and
    RMS torque, chattering (mean over the joints; ``chattering_max``: the worst joint's) and
    saturation (medians over the draws that converged), divergences, and on the real-loop
    scenarios whether the entry is within the effort budget (``within_budget``; None elsewhere)."""
    import pandas as pd

    real = {s.name for s in SCENARIOS if real_loop(s.tuned_on)}
    out = []
    for (entry, scenario), g in runs.groupby(["entry", "scenario"], sort=False):
        ok = g[g["status"] == "ok"]
        worst = ok["chattering_max"].median() if "chattering_max" in ok else math.nan
        out.append({"entry": entry, "scenario": scenario, "runs": len(g), "diverged": int((g["status"] != "ok").sum()),
                    "median_sum_rms": ok["sum_rms"].median(), "worst_sum_rms": ok["sum_rms"].max(),
                    "median_settling_time": ok["settling_time"].median(), "tau_peak": ok["tau_peak"].median(),
                    "tau_rms": ok["tau_rms"].median(), "chattering": ok["chattering"].median(),
                    "saturation_fraction": ok["saturation_fraction"].median(), "chattering_max": worst,
                    "within_budget": (bool(worst <= effort_budget) if scenario in real else None)})
    # a fixed row order (scenarios as in SCENARIOS, entries as registered; others after, by name),
    # whatever order the runs finished in, so that tied rows come out the same every time
    scenarios = [s.name for s in SCENARIOS]
    entries = list(all_entries())
    rank = {e: i for i, e in enumerate(entries)}
    board = pd.DataFrame(out)
    if board.empty:
        return board
    key = board.assign(_s=[scenarios.index(s) if s in scenarios else len(scenarios) for s in board["scenario"]],
                       _e=[rank.get(e, len(rank)) for e in board["entry"]])
    return key.sort_values(["_s", "_e", "scenario", "entry"], kind="stable").drop(columns=["_s", "_e"]).reset_index(
        drop=True)


def tuning_trials(out: Path, names: list[str], tuning: str) -> Any:
    """Every trial of the entries' tuning on ``tuning``: entry, Σ RMS, chattering (worst joint,
    mean over the draws), state (COMPLETE, or PRUNED: diverged or over the budget), read from
    each study's trials.csv."""
    import pandas as pd

    frames = []
    for name in names:
        path = _tuning_dir(out, name, tuning) / "trials.csv"
        if not path.is_file():
            continue
        t = pd.read_csv(path)
        frames.append(pd.DataFrame({"entry": name, "state": t["state"],
                                    "sum_rms": t.get("user_attrs_sum_rms", pd.Series(math.nan, index=t.index)),
                                    "chattering": t.get("user_attrs_chattering", pd.Series(math.nan, index=t.index))}))
    cols = ["entry", "state", "sum_rms", "chattering"]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=cols)


def pareto_front(points: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated rows of ``points`` (k, 2), both columns minimised, sorted by
    the first column."""
    order = np.lexsort((points[:, 1], points[:, 0]))
    front, best = [], math.inf
    for i in order:
        if points[i, 1] < best:
            front.append(i)
            best = points[i, 1]
    return np.array(front, dtype=int)


def pareto_figure(trials, board, tuning: str, effort_budget: float, path: Path) -> None:
    """Σ RMS against chattering for every tuning trial (hollow: infeasible or diverged-free but
    over the budget), the non-dominated front over all trials, the budget, and each entry's
    evaluated result on the real-loop scenario (stars)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, ax = plt.subplots(figsize=(8.5, 5.5))
    entries = list(dict.fromkeys(board["entry"]))
    colours = plt.cm.tab20(np.linspace(0, 1, max(len(entries), 1)))
    t = trials[np.isfinite(trials["sum_rms"].astype(float)) & np.isfinite(trials["chattering"].astype(float))]
    for k, entry in enumerate(entries):
        mine = t[t["entry"] == entry]
        feasible = mine["chattering"] <= effort_budget
        ax.scatter(mine["chattering"][feasible], mine["sum_rms"][feasible], s=14, color=colours[k], alpha=0.7,
                   label=entry)
        ax.scatter(mine["chattering"][~feasible], mine["sum_rms"][~feasible], s=14, facecolors="none",
                   edgecolors=colours[k], alpha=0.7)
    if len(t):
        pts = t[["chattering", "sum_rms"]].to_numpy(dtype=float)
        front = pts[pareto_front(pts)]
        ax.step(front[:, 0], front[:, 1], where="post", color="black", lw=1.2, label="non-dominated front")
    scenario = next(s.name for s in SCENARIOS if s.tuned_on == tuning)
    done = board[board["scenario"] == scenario]
    for k, entry in enumerate(entries):
        row = done[done["entry"] == entry]
        if len(row) and np.isfinite(row.iloc[0]["chattering_max"]):
            ax.scatter(row.iloc[0]["chattering_max"], row.iloc[0]["median_sum_rms"], marker="*", s=140,
                       color=colours[k], edgecolors="black", linewidths=0.6, zorder=5)
    ax.axvline(effort_budget, color="red", ls="--", lw=1, label=f"effort budget {effort_budget:g} N·m/s")
    ax.set_xscale("log")
    ax.set_yscale("log")  # a diverging-but-bounded trial is 1000 times worse than the front
    lo, hi = ax.get_xlim()
    subs = (1.0, 2.0, 5.0) if hi / lo <= 1e3 else (1.0,)
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(matplotlib.ticker.LogLocator(base=10, subs=subs if axis is ax.xaxis else (1.0, 2.0, 5.0)))
        axis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
        axis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("chattering index, worst joint (N·m/s)")
    ax.set_ylabel("Σ RMS (rad)")
    ax.set_title(f"fosmc compare, tuned on {tuning}: every trial (hollow: over the budget)\n"
                 f"★ the tuned gains evaluated on {scenario}", fontsize=10)
    ax.legend(fontsize=6.5, ncol=2, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def pair_tests(runs) -> Any:
    """For every pair of entries and every scenario with draws: Wilcoxon's signed-rank test on
    Σ RMS paired by draw (draws where both converged) and Fisher's exact test on the
    divergence counts."""
    import pandas as pd
    from scipy.stats import fisher_exact, wilcoxon

    rows = []
    entries = list(dict.fromkeys(runs["entry"]))
    for scenario, g in runs.groupby("scenario", sort=False):
        if g["draw"].max() == 0:
            continue
        wide = g.pivot(index="draw", columns="entry", values="sum_rms")
        div = g.assign(bad=g["status"] != "ok").groupby("entry")["bad"].agg(["sum", "count"])
        for a_i, a in enumerate(entries):
            for b in entries[a_i + 1:]:
                both = wide[[a, b]].dropna()
                d = (both[a] - both[b]).to_numpy()
                p_w = math.nan
                if len(d) >= 2 and np.any(d != 0):
                    p_w = float(wilcoxon(both[a], both[b]).pvalue)
                table = [[int(div.loc[a, "sum"]), int(div.loc[a, "count"] - div.loc[a, "sum"])],
                         [int(div.loc[b, "sum"]), int(div.loc[b, "count"] - div.loc[b, "sum"])]]
                rows.append({"scenario": scenario, "a": a, "b": b, "paired_draws": len(d),
                             "median_diff_sum_rms": float(np.median(d)) if len(d) else math.nan,
                             "wilcoxon_p": p_w, "diverged_a": table[0][0], "diverged_b": table[1][0],
                             "fisher_p": float(fisher_exact(table).pvalue)})
    return pd.DataFrame(rows)


def figure(board, path: Path) -> None:
    """Heat map of median Σ RMS, entries x scenarios; divergences written in the cells."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    entries = list(dict.fromkeys(board["entry"]))
    scenarios = list(dict.fromkeys(board["scenario"]))
    val = np.full((len(entries), len(scenarios)), np.nan)
    div = np.zeros_like(val, dtype=int)
    runs = np.zeros_like(val, dtype=int)
    for r in board.itertuples():
        i, j = entries.index(r.entry), scenarios.index(r.scenario)
        val[i, j], div[i, j], runs[i, j] = r.median_sum_rms, r.diverged, r.runs
    fig, ax = plt.subplots(figsize=(1.3 * len(scenarios) + 3, 0.45 * len(entries) + 1.5))
    with np.errstate(divide="ignore", invalid="ignore"):
        shade = np.log10(val)
    im = ax.imshow(shade, cmap="viridis_r", aspect="auto")
    rgb = im.cmap(im.norm(shade))[..., :3]
    light = np.isnan(val) | (rgb @ np.array([0.299, 0.587, 0.114]) > 0.5)  # empty cells are white
    for i in range(len(entries)):
        for j in range(len(scenarios)):
            text = "—" if np.isnan(val[i, j]) else f"{val[i, j]:.3g}"
            if div[i, j]:
                text += f"\n×{div[i, j]}/{runs[i, j]}"
            colour = ("#b00000" if light[i, j] else "#ffb3b3") if div[i, j] else ("black" if light[i, j] else "white")
            ax.text(j, i, text, ha="center", va="center", fontsize=7, color=colour)
    ax.set_xticks(range(len(scenarios)), scenarios, rotation=30, ha="right")
    ax.set_yticks(range(len(entries)), entries)
    fig.colorbar(im, ax=ax, label="log10 median Σ RMS (rad)")
    ax.set_title("fosmc compare: median Σ RMS (×: diverged runs)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def budget_verdict(scenario: str, g, effort_budget: float) -> str:
    """The real-loop line: the best entry within the effort budget and how far each other is,
    in accuracy from it and in chattering from the budget."""
    clean = g[g["diverged"] == 0]
    inside = clean[clean["within_budget"] == True].sort_values("median_sum_rms", kind="stable")  # noqa: E712 - an object column
    if inside.empty:
        return (f"{scenario}: no entry meets the effort budget of {effort_budget:g} N·m/s without diverging (least "
                f"chattering: {number(clean['chattering_max'].min())} N·m/s).")
    best = inside.iloc[0]
    others = []
    for r in clean.sort_values("median_sum_rms", kind="stable").itertuples():
        if r.entry == best["entry"]:
            continue
        gap = f"{100 * (r.median_sum_rms / best['median_sum_rms'] - 1):+.0f} % Σ RMS"
        where = "within" if r.within_budget else f"{r.chattering_max / effort_budget:.1f}× over"
        others.append(f"{r.entry} {gap}, {number(r.chattering_max)} N·m/s ({where})")
    dropped = g[g["diverged"] > 0]["entry"].tolist()
    tail = f"; diverged: {', '.join(dropped)}" if dropped else ""
    return (f"{scenario}: within the effort budget of {effort_budget:g} N·m/s, {best['entry']} tracks best (median "
            f"Σ RMS {number(best['median_sum_rms'])} rad, chattering {number(best['chattering_max'])} N·m/s on its worst "
            f"joint); {len(inside)} of {len(g)} entries meet the budget. The others: " + "; ".join(others) + tail + ".")


def verdict(board, effort_budget: float = DEFAULT_EFFORT_BUDGET) -> str:
    """A paragraph from the numbers: per scenario the best entry that never diverged (on a
    real loop: within the effort budget), and where the two AFoIFxTSM entries rank."""
    lines = []
    for scenario, g in board.groupby("scenario", sort=False):
        if "within_budget" in g and g["within_budget"].notna().any():
            lines.append(budget_verdict(scenario, g, effort_budget))
            continue
        clean = g[g["diverged"] == 0].sort_values("median_sum_rms", kind="stable")
        if clean.empty:
            lines.append(f"{scenario}: every entry diverged at least once.")
            continue
        best = clean.iloc[0]
        ranks = {e: k + 1 for k, e in enumerate(clean["entry"])}
        ours = []
        for e in ("AFoIFxTSM explicit", "AFoIFxTSM implicit"):
            row = g[g["entry"] == e]
            if row.empty:
                continue
            if e in ranks:
                ours.append(f"{e} ranks {ranks[e]} of {len(clean)} ({number(row.iloc[0]['median_sum_rms'])})")
            else:
                ours.append(f"{e} diverged in {int(row.iloc[0]['diverged'])} of {int(row.iloc[0]['runs'])} runs")
        lines.append(f"{scenario}: {best['entry']} tracks best among the entries that never diverged (median Σ RMS "
                     f"{number(best['median_sum_rms'])} rad); " + "; ".join(ours) + ".")
    return "\n".join(f"- {x}" for x in lines)


def report(board, pairs, budget: Budget, wall: float, quick: bool, effort_budget: float = DEFAULT_EFFORT_BUDGET) -> str:
    head = (f"# fosmc compare{' --quick' if quick else ''}\n\n"
            f"{len(set(board['entry']))} entries, {len(set(board['scenario']))} scenarios; each entry tuned with "
            f"{budget.trials} trials × {budget.draws} uncertainty draws ({budget.t_tune:g} s runs, Σ RMS, no "
            f"divergence allowed; tuning seeds disjoint from the evaluation seeds) twice: on the ideal loop with "
            f"|τ| ≤ {TUNING_TORQUE_LIMIT:g} N·m (gains for the scenarios built on `paper`) and on `hardware` "
            f"(its 40 N·m; gains for `hardware` and `hardware-mc`; the governed laws also tune "
            f"`governor_acceleration`; a trial whose chattering index exceeds the effort budget of {effort_budget:g} N·m/s "
            f"is infeasible there, and the real-loop scenarios rank only the entries within it), evaluated over "
            f"{budget.eval_draws} draws where a scenario has draws ({budget.t_eval:g} s runs). Wall time {wall:.0f} s."
            "\n\n![leaderboard](leaderboard.png)\n\n![Σ RMS against chattering on hardware](pareto-hardware.png)\n\n"
            "## Verdict\n\n" + verdict(board, effort_budget) + "\n")
    parts = [head]
    cols = ["median_sum_rms", "worst_sum_rms", "median_settling_time", "tau_peak", "tau_rms", "chattering",
            "saturation_fraction"]
    for scenario, g in board.groupby("scenario", sort=False):
        real = g["within_budget"].notna().any()
        extra = " worst-joint chattering | within budget |" if real else ""
        parts.append(f"\n## {scenario}\n\n| entry | diverged | median Σ RMS | worst Σ RMS | settling (s) | peak τ | "
                     f"RMS τ | chattering | saturated |{extra}\n|---|---|---|---|---|---|---|---|---|{'---|---|' if real else ''}\n")
        order = (g.assign(_out=g["within_budget"] != True).sort_values(["_out", "median_sum_rms"], kind="stable")  # noqa: E712
                 if real else g.sort_values("median_sum_rms", kind="stable"))
        for r in order.itertuples():
            row = f"| {r.entry} | {r.diverged}/{r.runs} | " + " | ".join(number(getattr(r, c)) for c in cols) + " |"
            if real:
                row += f" {number(r.chattering_max)} | {'yes' if r.within_budget else 'no'} |"
            parts.append(row + "\n")
    if len(pairs):
        sig = pairs[(pairs["wilcoxon_p"] < 0.05) | (pairs["fisher_p"] < 0.05)]
        parts.append("\n## Paired tests\n\nWilcoxon signed-rank on Σ RMS paired by draw, Fisher's exact test on the "
                     f"divergence counts, every pair of entries in every scenario with draws ({len(pairs)} pairs, all in "
                     "`pairs.csv`). Pairs involving AFoIFxTSM with p < 0.05:\n\n| scenario | a | b | median a − b | "
                     "Wilcoxon p | diverged a / b | Fisher p |\n|---|---|---|---|---|---|---|\n")
        for r in sig[sig["a"].str.startswith("AFoIFxTSM") | sig["b"].str.startswith("AFoIFxTSM")].itertuples():
            parts.append(f"| {r.scenario} | {r.a} | {r.b} | {number(r.median_diff_sum_rms, '.3g')} | {number(r.wilcoxon_p, '.2g')} | "
                         f"{r.diverged_a} / {r.diverged_b} | {number(r.fisher_p, '.2g')} |\n")
    parts.append("\nThe tuned gains of every entry are in `gains/<entry>.toml` (ideal loop) and "
                 "`gains/<entry>-hardware.toml` (run one with `fosmc run`); every run is in `runs.parquet`.\n")
    return "".join(parts)
