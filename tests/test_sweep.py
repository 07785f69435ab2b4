"""Studies: planning, failure isolation, resume after an interruption, table contents."""

import os
import signal
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest

from extras import require

pd = require("pandas")
require("pyarrow")

from fosmc.config import load_config  # noqa: E402
from fosmc.errors import ConfigError  # noqa: E402
from fosmc.metrics import rms  # noqa: E402
from fosmc.build import run  # noqa: E402
from fosmc.sweep import StudySpec, load_study, plan, sweep  # noqa: E402


def test_plan_is_the_grid_times_seeded_draws():
    spec = StudySpec(grid={"controller.kind": ["afoifxtsm", "aftfosmc"], "sim.dt": [1e-4, 5e-5]}, n=3, seed=1,
                     random={"uncertainty.seed": {"integers": [0, 10**9]}, "uncertainty.mass": {"uniform": [0, 0.3]}})
    runs = plan(spec)
    assert len(runs) == 12 and len({r.run_id for r in runs}) == 12
    assert [r.run_id for r in plan(spec)] == [r.run_id for r in runs]  # same study, same ids
    assert all(0 <= r.overrides["uncertainty.mass"] <= 0.3 for r in runs)
    other = plan(spec.model_copy(update={"seed": 2}))
    assert [r.overrides["uncertainty.seed"] for r in other] != [r.overrides["uncertainty.seed"] for r in runs]


@pytest.mark.parametrize(("table", "match"), [
    ({"random": {"a.b": {"uniform": [0, 1]}}}, "study.n must be >= 1"),
    ({"random": {"a.b": {"uniform": [0, 1], "normal": [0, 1]}}, "n": 2}, "exactly one of"),
    ({"grid": {"a.b": []}}, "needs at least one value"),
    ({"grid": {"a.b": [1, 1]}}, "plans the same run twice"),
    # equal grid points whose draws coincide, and a draw that overrides the grid's key
    ({"grid": {"a.b": [1, 1]}, "random": {"c.d": {"choice": [1]}}, "n": 2}, "plans the same run twice"),
    ({"grid": {"a.b": [1, 2]}, "random": {"a.b": {"choice": [1]}}, "n": 1}, "plans the same run twice"),
])
def test_bad_studies_are_refused(table, match):
    with pytest.raises(ValueError, match=match):  # ConfigError from the plan, or the spec's own validation
        plan(StudySpec(**table))


def test_study_files_and_overrides(tmp_path):
    assert load_study("robustness").n == 500
    assert load_study("robustness", {"study.n": 20}).n == 20
    with pytest.raises(ConfigError, match=r"neither a study key \(they start with 'study.'"):
        load_study("beta", {"n": 3})
    with pytest.raises(ConfigError, match="study.nn"):
        load_study("beta", {"study.nn": 3})


def test_failing_runs_are_rows_and_the_study_goes_on(tmp_path):
    # each value is fine on its own (so the study starts); sim.dt = 3e-4 with sim.control_dt = 1e-3
    # is not a whole number of plant steps: that run fails, the others go on
    spec = StudySpec(set={"sim.t_final": 0.2}, grid={"sim.dt": [1e-4, 3e-4], "sim.control_dt": [6e-4, 1e-3]})
    info = sweep(spec, tmp_path, workers=2)
    df = pd.read_parquet(tmp_path / "results.parquet")
    assert len(df) == 4 and df["run_id"].is_unique and info["status"].get("error") == 1
    bad = df[(df["sim.dt"] == 3e-4) & (df["sim.control_dt"] == 1e-3)].iloc[0]
    assert bad["status"] == "error" and "sim.control_dt = 0.001 must be an integer multiple" in bad["message"]
    div = df[(df["sim.dt"] == 1e-4) & (df["sim.control_dt"] == 1e-3)].iloc[0]
    assert div["status"] == "diverged" and "diverged at t = 0.064" in div["message"]
    assert "likely to make the sampled loop diverge" in div["warnings"]  # StepSizeWarning, kept in the row
    ok = df[(df["sim.dt"] == 1e-4) & (df["sim.control_dt"] == 6e-4)].iloc[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the step-size warning of 6e-4 s (the row keeps it)
        direct = run(load_config("paper", {"sim.t_final": 0.2, "sim.dt": 1e-4, "sim.control_dt": 6e-4}))
    np.testing.assert_allclose([ok["e_rms_1"], ok["e_rms_2"]], rms(direct.e1), rtol=1e-12)
    again = sweep(spec, tmp_path, workers=2)
    assert again["ran"] == 0 and again["skipped"] == 4 and len(pd.read_parquet(tmp_path / "results.parquet")) == 4


def test_a_value_no_run_can_take_is_refused_before_the_study_starts(tmp_path):
    spec = StudySpec(set={"sim.t_final": 0.2}, grid={"sim.dt": [1e-4, 1e-3], "controller.beta": [0.99, 1.5]})
    with pytest.raises(ConfigError, match=r"study.grid.controller.beta = 1.5: controller.beta = 1.5 is out of range"):
        sweep(spec, tmp_path / "s", workers=2)
    assert not (tmp_path / "s" / "results.parquet").exists()


def test_resume_after_a_kill_loses_nothing_and_duplicates_nothing(tmp_path):
    study = tmp_path / "study.toml"
    study.write_text('[study]\nname = "resume"\nbase = "paper"\nworkers = 1\n'
                     '[study.set]\n"sim.t_final" = 20.0\n'
                     '[study.grid]\n"controller.sigma4" = [' + ", ".join(str(5.0 + i) for i in range(30)) + "]\n")
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "fosmc.cli", "sweep", str(study), "--out", str(out)]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    table = out / "results.parquet"
    deadline = time.monotonic() + 120
    while not table.exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)  # the CLI and its worker processes, mid-study
    proc.wait()
    first = pd.read_parquet(table)
    assert 1 <= len(first) < 30
    subprocess.run(cmd, check=True, capture_output=True)
    final = pd.read_parquet(table)
    assert len(final) == 30 and final["run_id"].is_unique and (final["status"] == "ok").all()
    kept = final.set_index("run_id").loc[first["run_id"], "e_rms_1"].to_numpy()
    np.testing.assert_array_equal(kept, first["e_rms_1"].to_numpy())
    assert sorted(final["controller.sigma4"]) == [5.0 + i for i in range(30)]


def test_grid_keys_that_move_together():
    spec = StudySpec(grid={"controller.eta1,controller.eta2": [[0.1, 0.2], [1.0, 2.0]], "sim.dt": [1e-4]})
    runs = plan(spec)
    assert [(r.overrides["controller.eta1"], r.overrides["controller.eta2"]) for r in runs] == [(0.1, 0.2), (1.0, 2.0)]
    with pytest.raises(ConfigError, match="each value must be a list of 2"):
        plan(StudySpec(grid={"controller.eta1,controller.eta2": [[0.1]]}))


def test_dask_local_cluster_gives_the_same_table_as_local_processes(tmp_path):
    require("distributed")
    spec = StudySpec(set={"sim.t_final": 0.2}, grid={"controller.kind": ["afoifxtsm", "aftfosmc"],
                                                     "controller.beta": [0.9, 0.99]})
    local = sweep(spec, tmp_path / "local", workers=2)
    dask = sweep(spec, tmp_path / "dask", workers=2, scheduler="local-cluster")
    assert local["status"] == dask["status"] == {"ok": 4} and dask["backend"] == "local-cluster"
    a = pd.read_parquet(tmp_path / "local" / "results.parquet").set_index("run_id").sort_index()
    b = pd.read_parquet(tmp_path / "dask" / "results.parquet").set_index("run_id").sort_index()
    metrics = [c for c in a.columns if c.startswith(("e_rms", "sum_rms", "tau_", "xi_", "chattering", "settling"))]
    pd.testing.assert_frame_equal(a[metrics], b[metrics])


def test_unreachable_scheduler_is_a_clear_error(tmp_path):
    require("distributed")
    with pytest.raises(Exception, match="tcp://127.0.0.1:1"):
        sweep(StudySpec(set={"sim.t_final": 0.05}), tmp_path, scheduler="tcp://127.0.0.1:1")


def test_a_base_config_key_on_the_command_line_applies_to_every_run():
    from fosmc.sweep import load_study, plan, spec_hash

    plain, short = load_study("beta"), load_study("beta", {"sim.t_final": 1.0})
    assert short.set["sim.t_final"] == 1.0 and spec_hash(short) != spec_hash(plain)
    assert all(p.overrides["sim.t_final"] == 1.0 for p in plan(short))
