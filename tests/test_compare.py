"""fosmc compare on a tiny budget: every output file, the fairness rules (same budget, disjoint
seeds, gains tuned on the loop a scenario is built on), resuming without repeating work (after
a truncated table and after a real Ctrl-C), and tuned gains that re-run with fosmc run."""

import json
import os
import shutil
import signal
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from extras import require

require("optuna")

from fosmc.build import run  # noqa: E402
from fosmc.config import load_config  # noqa: E402
from fosmc.errors import ConfigError, OutputError  # noqa: E402
from fosmc.experiments import compare as C  # noqa: E402
from fosmc.tune import TUNING_SEED_BASE  # noqa: E402

TINY = C.Budget(trials=2, draws=2, eval_draws=2, t_tune=1.2, t_eval=1.5)  # past metrics.transient: chattering measured
SIX = ["AFoIFxTSM implicit", "FxTSM implicit", "AFTFOSMC explicit", "computed torque",
       "super-twisting implicit", "adaptive sliding mode"]


@pytest.fixture(scope="module")
def done(tmp_path_factory):
    out = tmp_path_factory.mktemp("cmp") / "c"
    return out, C.compare(out, budget=TINY, entries=SIX, workers=2)


def test_compare_writes_the_leaderboard_files(done):
    out, res = done
    for name in ("leaderboard.csv", "leaderboard.parquet", "leaderboard.md", "leaderboard.png", "pairs.csv",
                 "runs.parquet", "compare.json"):
        assert (out / name).is_file(), name
    board = pd.read_parquet(out / "leaderboard.parquet")
    assert set(board["entry"]) == set(SIX) and len(SIX) >= 6
    assert set(board["scenario"]) == {s.name for s in C.SCENARIOS}
    per_entry = 3 + 4 * TINY.eval_draws  # three one-run scenarios, four with draws
    assert res["runs"] == len(SIX) * per_entry == len(pd.read_parquet(out / "runs.parquet"))
    for col in ("median_sum_rms", "worst_sum_rms", "median_settling_time", "tau_peak", "tau_rms", "chattering",
                "saturation_fraction", "diverged"):
        assert col in board.columns
    md = (out / "leaderboard.md").read_text()
    assert "## Verdict" in md and "tracks best" in md and "## hardware-mc" in md
    pairs = pd.read_csv(out / "pairs.csv")
    assert len(pairs) == 4 * len(SIX) * (len(SIX) - 1) // 2  # every pair in every scenario with draws
    assert pairs["fisher_p"].between(0, 1).all()


def _trials(out, name, tuning):
    return pd.read_csv(C._tuning_dir(out, name, tuning) / "trials.csv")


def test_every_entry_got_the_same_tuning_budget_on_seeds_it_is_not_judged_on(done):
    out, _ = done
    for name in SIX:
        for tuning in C.TUNING:
            where = C._tuning_dir(out, name, tuning)
            if tuning == "hardware" and (where / "FAILED.txt").is_file():  # no trial within the effort budget
                assert "within the effort budget" in (where / "FAILED.txt").read_text()
                assert len(_trials(out, name, tuning)) == TINY.trials
                continue
            saved = json.loads((where / "tune.json").read_text())
            budget = C.DEFAULT_EFFORT_BUDGET if tuning == "hardware" else None
            assert saved["robustness"]["draws"] == TINY.draws and saved["objective"] == {
                "effort": 0.0, "chattering": 0.0, "chattering_budget": budget}
            assert min(saved["tuning_seeds"]) >= TUNING_SEED_BASE
            assert len(_trials(out, name, tuning)) == TINY.trials
    seeds = [C.SCENARIOS[2].draw(i)["uncertainty.seed"] for i in range(TINY.eval_draws)]
    assert max(seeds) < TUNING_SEED_BASE


def test_hardware_scenarios_run_gains_tuned_on_hardware_with_the_governor(done):
    out, _ = done
    hw = load_config(C.gains_file(out, "AFoIFxTSM implicit", "hardware"))
    assert hw.actuator.torque_limit == 40.0 and hw.sim.control_dt == 1e-3
    assert "params_governor_acceleration" in _trials(out, "AFoIFxTSM implicit", "hardware").columns
    assert "params_governor_acceleration" not in _trials(out, "AFoIFxTSM implicit", "ideal").columns
    assert "params_governor_acceleration" not in _trials(out, "computed torque", "hardware").columns
    ideal = load_config(C.gains_file(out, "AFoIFxTSM implicit", "ideal"))
    assert ideal.controller.governor_acceleration == 0.0  # the paper config's (none)
    assert hw.controller.governor_acceleration != 2.0  # tuned, not the hardware config's
    assert {s.name for s in C.SCENARIOS if s.tuned_on == "hardware"} == {"hardware", "hardware-mc"}


@pytest.mark.parametrize(("tuning", "scenario"), [("ideal", "paper"), ("hardware", "hardware")])
def test_tuned_gains_rerun_with_fosmc_run(done, tuning, scenario):
    from fosmc.outputs import run_summary

    out, _ = done
    runs = pd.read_parquet(out / "runs.parquet").set_index("run_id")
    for name in ("computed torque", "AFoIFxTSM implicit"):
        cfg = load_config(C.gains_file(out, name, tuning), {"sim.t_final": TINY.t_eval})
        assert run_summary(run(cfg), cfg)["sum_rms"] == pytest.approx(
            runs.loc[f"{C._entry_slug(name)}/{scenario}/0", "sum_rms"], rel=1e-12)


def test_a_rerun_resumes_without_repeating_work(done):
    out, _ = done
    table = pd.read_parquet(out / "runs.parquet")
    table.iloc[:-5].to_parquet(out / "runs.parquet", index=False)  # as if killed before the last five
    again = C.compare(out, budget=TINY, entries=SIX, workers=2)
    assert again["new_runs"] == 5 and again["runs"] == len(table)
    for name in SIX:
        assert all(len(_trials(out, name, tuning)) == TINY.trials for tuning in C.TUNING)
    assert C.compare(out, budget=TINY, entries=SIX, workers=2)["new_runs"] == 0
    with pytest.raises(OutputError, match="other settings"):
        C.compare(out, budget=C.Budget(3, 2, 2, 0.3, 0.5), entries=SIX)


_CHILD = """
import sys
from fosmc.experiments import compare as C
def progress(stage, k, n):
    print(stage, k, n, flush=True)
a = sys.argv
budget = C.Budget(int(a[2]), int(a[3]), int(a[4]), float(a[5]), float(a[6]))
C.compare(a[1], budget=budget, entries=a[7:], workers=1, progress=progress)
"""


def _interactive() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # as a terminal has it (see test_data_safety)


def test_a_compare_stopped_with_ctrl_c_keeps_its_runs_and_resumes(done, tmp_path):
    """A real SIGINT in the middle of the runs: every finished run is in runs.parquet, and the
    rerun runs only the others and no new trial."""
    src, _ = done
    out = tmp_path / "c"
    out.mkdir()
    for part in ("tuning", "gains", "compare.json"):  # the tuning is done: the child goes straight to the runs
        (shutil.copytree if (src / part).is_dir() else shutil.copy)(src / part, out / part)
    budget = [TINY.trials, TINY.draws, TINY.eval_draws, TINY.t_tune, TINY.t_eval]
    proc = subprocess.Popen([sys.executable, "-c", _CHILD, str(out), *map(str, budget), *SIX], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True, preexec_fn=_interactive)
    total = None
    for line in proc.stdout:
        stage, k, n = line.split()
        if stage == "runs" and int(k) >= 8:
            total = int(n)
            os.killpg(proc.pid, signal.SIGINT)
            break
    _, err = proc.communicate(timeout=120)
    assert total is not None and proc.returncode != 0 and "KeyboardInterrupt" in err, err
    kept = pd.read_parquet(out / "runs.parquet")
    assert 8 <= len(kept) < total and kept["run_id"].is_unique
    again = C.compare(out, budget=TINY, entries=SIX, workers=2)
    assert again["new_runs"] == total - len(kept) and again["runs"] == total
    for name in SIX:
        assert all(len(_trials(out, name, tuning)) == TINY.trials for tuning in C.TUNING)


def test_bad_compare_input(tmp_path):
    with pytest.raises(ConfigError, match="unknown entries"):
        C.compare(tmp_path / "x", budget=TINY, entries=["PID"])
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match="holds other files"):
        C.compare(tmp_path / "busy", budget=TINY, entries=SIX[:1])


def test_pair_tests_against_scipy_on_a_known_table():
    rows = []
    rng = np.random.default_rng(0)
    for i in range(12):
        for e, shift in (("A", 0.0), ("B", 0.01)):
            rows.append({"entry": e, "scenario": "mc", "draw": i, "status": "ok", "sum_rms": 0.02 + shift + 1e-3 * rng.standard_normal()})
    rows[1]["status"], rows[1]["sum_rms"] = "diverged", np.nan
    p = C.pair_tests(pd.DataFrame(rows))
    from scipy.stats import fisher_exact, wilcoxon

    a = np.array([r["sum_rms"] for r in rows if r["entry"] == "A"])
    b = np.array([r["sum_rms"] for r in rows if r["entry"] == "B"])
    keep = ~np.isnan(a) & ~np.isnan(b)
    assert p.loc[0, "wilcoxon_p"] == pytest.approx(wilcoxon(a[keep], b[keep]).pvalue)
    assert p.loc[0, "fisher_p"] == pytest.approx(fisher_exact([[0, 12], [1, 11]]).pvalue)
    assert p.loc[0, "paired_draws"] == 11 and p.loc[0, "diverged_b"] == 1


def test_the_command_line_refuses_a_directory_of_other_files(tmp_path):
    from click.testing import CliRunner

    from fosmc.cli import main

    (tmp_path / "notes.txt").write_text("mine")
    res = CliRunner().invoke(main, ["compare", "--quick", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "holds other files and no compare.json" in res.output
    assert "fosmc compare --quick --out" in CliRunner().invoke(main, ["compare", "--help"]).output


def test_the_real_loop_is_ranked_within_the_effort_budget(done):
    out, _ = done
    assert (out / "pareto-hardware.png").is_file()
    assert json.loads((out / "compare.json").read_text())["effort_budget"] == C.DEFAULT_EFFORT_BUDGET
    board = pd.read_parquet(out / "leaderboard.parquet")
    real = board[board["scenario"].isin(["hardware", "hardware-mc"])]
    assert real["within_budget"].notna().all() and board[board["scenario"] == "paper"]["within_budget"].isna().all()
    np.testing.assert_array_equal(real["within_budget"].astype(bool), real["chattering_max"] <= C.DEFAULT_EFFORT_BUDGET)
    md = (out / "leaderboard.md").read_text()
    assert "within the effort budget of 1000 N·m/s" in md and "pareto-hardware.png" in md
    trials = C.tuning_trials(out, SIX, "hardware")
    assert len(trials) == len(SIX) * TINY.trials and trials["chattering"].notna().any()
    # a trial over the budget is pruned with its reason, never the best
    for name in SIX:
        t = _trials(out, name, "hardware")
        over = t["user_attrs_chattering"] > C.DEFAULT_EFFORT_BUDGET
        assert (t.loc[over, "state"] == "PRUNED").all()


def test_pareto_front_is_the_non_dominated_set():
    rng = np.random.default_rng(3)
    pts = rng.uniform(size=(200, 2))
    front = set(C.pareto_front(pts).tolist())
    brute = {i for i in range(len(pts))
             if not any((pts[j] <= pts[i]).all() and (pts[j] < pts[i]).any() for j in range(len(pts)))}
    assert front == brute


def test_budget_verdict_names_the_best_within_and_the_distance_of_the_others():
    board = pd.DataFrame([
        {"entry": "a", "scenario": "hardware", "runs": 1, "diverged": 0, "median_sum_rms": 0.030, "chattering_max": 4e3,
         "within_budget": False},
        {"entry": "b", "scenario": "hardware", "runs": 1, "diverged": 0, "median_sum_rms": 0.033, "chattering_max": 800.0,
         "within_budget": True},
        {"entry": "c", "scenario": "hardware", "runs": 1, "diverged": 1, "median_sum_rms": 0.031, "chattering_max": 10.0,
         "within_budget": True},
    ])
    line = C.budget_verdict("hardware", board, 1000.0)
    assert "b tracks best" in line and "1 of 3 entries meet the budget" in line
    assert "a -9 % Σ RMS, 4000 N·m/s (4.0× over)" in line and "diverged: c" in line


def test_an_effort_budget_out_of_range_is_named(tmp_path):
    with pytest.raises(ConfigError, match="--effort-budget"):
        C.compare(tmp_path / "x", budget=TINY, entries=SIX[:1], effort_budget=0.0)


def test_leaderboard_rows_do_not_depend_on_the_order_runs_finished(done):
    out, _ = done
    runs = pd.read_parquet(out / "runs.parquet")
    a = C.leaderboard(runs)
    b = C.leaderboard(runs.sample(frac=1.0, random_state=3))
    pd.testing.assert_frame_equal(a, b)
    assert list(dict.fromkeys(a["scenario"])) == [s.name for s in C.SCENARIOS]
