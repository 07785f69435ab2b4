"""Nothing lost, nothing mixed: concurrent studies, resuming another study, interrupts, kills
during a save, overwriting, damaged tables, per-run noise and thinned logs."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from click.testing import CliRunner

from extras import require

pd = require("pandas")
require("pyarrow")

from fosmc.build import run  # noqa: E402
from fosmc.cli import main  # noqa: E402
from fosmc.config import load_config  # noqa: E402
from fosmc.errors import OutputError  # noqa: E402
from fosmc.outdir import staged  # noqa: E402
from fosmc.outputs import run_summary  # noqa: E402
from fosmc.result import Result  # noqa: E402
from fosmc.sweep import StudySpec, plan, sweep  # noqa: E402

CLI = [sys.executable, "-m", "fosmc.cli"]


def _study_file(path, name="safety", runs=30, t_final=0.2, extra=""):
    path.write_text(f'[study]\nname = "{name}"\nbase = "paper"\nworkers = 1\n'
                    f'[study.set]\n"sim.t_final" = {t_final}\n{extra}'
                    '[study.grid]\n"controller.sigma4" = [' + ", ".join(str(5.0 + i) for i in range(runs)) + "]\n")
    return path


def _interactive() -> None:
    """In the child: Ctrl-C as a terminal user has it. A test suite started as a background
    job of a non-interactive shell (as CI may) ignores SIGINT, and a child inherits that, so
    the CLI would never see the signal this test sends."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _wait_for(path, proc, timeout=120.0):
    deadline = time.monotonic() + timeout
    while not path.exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.02)
    assert path.exists(), "the study never wrote its table"


def test_a_second_study_on_the_same_directory_is_refused_and_the_first_completes(tmp_path):
    study = _study_file(tmp_path / "a.toml", runs=40, t_final=10.0)
    out = tmp_path / "out"
    first = subprocess.Popen([*CLI, "sweep", str(study), "--out", str(out)], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    _wait_for(out / ".lock", first)
    time.sleep(0.5)  # the lock file exists before it is taken
    second = subprocess.run([*CLI, "sweep", str(study), "--out", str(out)], capture_output=True, text=True)
    assert second.returncode == 2, second.stderr
    assert f"in use by another study (pid {first.pid})" in second.stderr and "Traceback" not in second.stderr
    _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    df = pd.read_parquet(out / "results.parquet")
    assert len(df) == 40 and df["run_id"].is_unique and (df["status"] == "ok").all()


def test_resuming_with_another_spec_is_refused(tmp_path):
    spec = StudySpec(name="one", set={"sim.t_final": 0.1}, grid={"controller.sigma4": [5.0, 6.0]})
    sweep(spec, tmp_path, workers=1)
    other = spec.model_copy(update={"grid": {"controller.sigma4": [5.0, 7.0]}})
    with pytest.raises(OutputError, match=r"holds another study \('one', spec [0-9a-f]{12}\).*start this study"):
        sweep(other, tmp_path, workers=1)
    again = sweep(spec.model_copy(update={"workers": 2}), tmp_path, workers=2)  # the worker count is not identity
    assert again["ran"] == 0 and again["skipped"] == 2
    df = pd.read_parquet(tmp_path / "results.parquet")
    assert set(df["study"]) == {"one"} and df["study_hash"].nunique() == 1
    assert json.loads((tmp_path / "study.json").read_text())["spec_hash"] == df["study_hash"].iloc[0]


def test_an_interrupt_keeps_every_finished_run(tmp_path):
    """In-process: the interrupt arrives right after the 5th run is reported, long before the
    periodic flush (2 s); the table still holds those 5 runs (or more that had finished)."""
    spec = StudySpec(name="int", set={"sim.t_final": 0.1}, grid={"controller.sigma4": [5.0 + i for i in range(40)]})
    seen = []

    def progress(done, total):
        seen.append(done)
        if done == 5:
            raise KeyboardInterrupt

    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        sweep(spec, tmp_path, workers=2, progress=progress)
    df = pd.read_parquet(tmp_path / "results.parquet")
    assert len(df) >= 5 and df["run_id"].is_unique
    assert time.monotonic() - t0 < 60
    info = sweep(spec, tmp_path, workers=2)  # resumes with the rest
    assert info["skipped"] == len(df) and len(pd.read_parquet(tmp_path / "results.parquet")) == 40


def test_sigint_to_the_cli_flushes_the_table(tmp_path):
    """A real Ctrl-C: the process group gets SIGINT; workers ignore it, the CLI writes every run
    it received, stops the workers and exits 130. A run is in the table or it was in flight
    (its signals may already be saved, at most one per worker)."""
    study = _study_file(tmp_path / "s.toml", runs=120, t_final=20.0)
    out = tmp_path / "out"
    proc = subprocess.Popen([*CLI, "sweep", str(study), "--out", str(out), "--workers", "2", "--signals"],
                            start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_interactive)
    _wait_for(out / "results.parquet", proc)
    time.sleep(0.7)  # between two periodic flushes
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    df = pd.read_parquet(out / "results.parquet")
    saved = {p.name for p in (out / "signals").iterdir()}
    assert set(df["run_id"]) <= saved and len(saved - set(df["run_id"])) <= 2
    assert 0 < len(df) < 120


def test_sigterm_flushes_the_table_too(tmp_path):
    study = _study_file(tmp_path / "s.toml", runs=120, t_final=20.0)
    out = tmp_path / "out"
    proc = subprocess.Popen([*CLI, "sweep", str(study), "--out", str(out), "--workers", "2", "--signals"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for(out / "results.parquet", proc)
    time.sleep(0.7)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    df = pd.read_parquet(out / "results.parquet")
    saved = {p.name for p in (out / "signals").iterdir()}
    assert set(df["run_id"]) <= saved and len(saved - set(df["run_id"])) <= 2


def test_a_study_with_failed_runs_exits_1_with_the_counts(tmp_path):
    # sim.dt = 3e-4 with sim.control_dt = 1e-3 or 2e-3: each value fine alone (the study starts),
    # together not a whole number of plant steps (the runs fail)
    study = tmp_path / "s.toml"
    study.write_text('[study]\nname = "safety"\nbase = "paper"\nworkers = 1\n[study.set]\n"sim.t_final" = 0.1\n'
                     '[study.grid]\n"sim.dt" = [3e-4]\n"sim.control_dt" = [1e-3, 2e-3]\n')
    res = subprocess.run([*CLI, "sweep", str(study), "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert res.returncode == 1, res.stderr
    assert "table: 0 ok, 0 diverged, 2 error" in res.stdout
    assert "2 run(s) ended in error" in res.stderr and "Traceback" not in res.stderr


def test_a_damaged_table_names_the_way_out_and_rebuild_recovers(tmp_path):
    spec_file = _study_file(tmp_path / "s.toml", runs=3, t_final=0.1)
    out = tmp_path / "o"
    runner = CliRunner()
    assert runner.invoke(main, ["sweep", str(spec_file), "--out", str(out), "--workers", "1"]).exit_code == 0
    table = out / "results.parquet"
    table.write_bytes(table.read_bytes()[:200])  # truncated
    res = runner.invoke(main, ["sweep", str(spec_file), "--out", str(out), "--workers", "1"])
    assert res.exit_code == 2 and "cannot be read" in res.output and "--rebuild" in res.output
    res = runner.invoke(main, ["sweep", str(spec_file), "--out", str(out), "--workers", "1", "--rebuild"])
    assert res.exit_code == 0, res.output
    assert len(pd.read_parquet(table)) == 3 and list(out.glob("results.parquet.damaged-*"))


def test_run_refuses_another_run_and_overwrite_replaces_it_whole(tmp_path):
    out = tmp_path / "r"
    runner = CliRunner()
    base = ["run", "paper", "--set", "sim.t_final=0.2", "--out", str(out)]
    assert runner.invoke(main, base).exit_code == 0
    assert (out / "errors.png").exists()
    assert runner.invoke(main, base).exit_code == 0  # the same run again: harmless
    other = ["run", "paper", "--set", "sim.t_final=0.3", "--out", str(out), "--no-plots"]
    res = runner.invoke(main, other)
    assert res.exit_code == 2 and "already holds a different run" in res.output and "--overwrite" in res.output
    assert Result.load(out).t[-1] == pytest.approx(0.2)
    res = runner.invoke(main, [*other, "--overwrite"])
    assert res.exit_code == 0, res.output
    assert Result.load(out).t[-1] == pytest.approx(0.3)
    assert not (out / "errors.png").exists()  # the earlier run's plots went with it
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no staging left behind


def test_a_failed_write_leaves_the_earlier_output(tmp_path):
    out = tmp_path / "r"
    out.mkdir()
    (out / "keep.txt").write_text("earlier")
    with pytest.raises(RuntimeError), staged(out) as tmp:
        (tmp / "half.npz").write_text("partial")
        raise RuntimeError("killed mid-write")
    assert (out / "keep.txt").read_text() == "earlier" and not (out / "half.npz").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["r"]


def test_a_kill_during_an_overwriting_save_leaves_a_complete_result(tmp_path):
    out = tmp_path / "r"
    cmd = [*CLI, "run", "paper", "--no-plots", "--overwrite", "--out", str(out)]
    subprocess.run([*cmd, "--set", "sim.t_final=0.5"], check=True, capture_output=True)
    for delay in (0.3, 0.9, 1.1, 1.3, 1.5, 2.1):
        proc = subprocess.Popen([*cmd, "--set", "sim.t_final=20"], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        time.sleep(delay)
        proc.kill()
        proc.wait()
        r = Result.load(out)  # the earlier run or the new one, complete either way
        assert r.t[-1] in (pytest.approx(0.5), pytest.approx(20.0))
        assert r.t.size == round(r.t[-1] / 1e-4) + 1
        assert json.loads((out / "summary.json").read_text())["t_final"] == pytest.approx(r.t[-1])
    subprocess.run([*cmd, "--set", "sim.t_final=0.5"], check=True, capture_output=True)
    assert [p.name for p in tmp_path.iterdir()] == ["r"]  # a killed write's staging is cleaned up


def test_a_noise_monte_carlo_draws_a_sequence_per_run_and_one_row_replays(tmp_path):
    spec = StudySpec(name="noise", set={"sim.t_final": 0.05, "sim.noise_q": 1e-3}, n=20, seed=3,
                     random={"uncertainty.seed": {"integers": [0, 10**6]}})
    runs = plan(spec)
    seeds = [r.overrides["sim.noise_seed"] for r in runs]
    assert len(set(seeds)) == 20
    sweep(spec, tmp_path, workers=2, signals=True)
    df = pd.read_parquet(tmp_path / "results.parquet")
    taus = {rid: Result.load(tmp_path / "signals" / rid).tau for rid in df["run_id"]}
    firsts = {tau[1, 0] for tau in taus.values()}  # the first torque after the first noisy sample
    assert len(firsts) == 20
    row = df.iloc[7]
    overrides = {"sim.t_final": 0.05, "sim.noise_q": 1e-3, "uncertainty.seed": int(row["uncertainty.seed"]),
                 "sim.noise_seed": int(row["sim.noise_seed"])}
    alone = run(load_config("paper", overrides))
    np.testing.assert_array_equal(alone.tau, taus[row["run_id"]])
    quiet = plan(StudySpec(set={"sim.t_final": 0.05}, n=2, random={"uncertainty.seed": {"integers": [0, 9]}}))
    assert all("sim.noise_seed" not in r.overrides for r in quiet)  # noise-free runs are unchanged


@pytest.mark.parametrize("over", [{}, {"sim.noise_q": 1e-4, "sim.noise_dq": 1e-3}, {"controller.kind": "aftfosmc"}])
def test_thinned_logs_keep_every_kth_sample_and_the_full_metrics(over):
    cfg = load_config("paper", {"sim.t_final": 4.0, **over})
    full = run(cfg)
    for every in (2, 7, 1000, 39_999):
        thin_cfg = cfg.with_overrides({"sim.log_every": every})
        r = run(thin_cfg)
        idx = np.unique(np.r_[np.arange(0, full.t.size, every), full.t.size - 1])
        for name in ("t", "q", "dq", "qd", "dqd", "e1", "tau", "tau_d", "s", "e2", "xi"):
            np.testing.assert_array_equal(getattr(r, name), getattr(full, name)[idx], err_msg=name)
        assert run_summary(r, thin_cfg) == run_summary(full, cfg)


def test_a_thinned_run_that_diverges_keeps_its_last_sample():
    from fosmc.errors import DivergenceError

    cfg = load_config("paper", {"sim.t_final": 2.0, "controller.sigma3": 1.5})
    with pytest.warns(Warning), pytest.raises(DivergenceError) as full:
        run(cfg)
    thin_cfg = cfg.with_overrides({"sim.log_every": 10})
    with pytest.warns(Warning), pytest.raises(DivergenceError) as thin:
        run(thin_cfg)
    assert str(thin.value) == str(full.value)
    f, r = full.value.result, thin.value.result
    idx = np.unique(np.r_[np.arange(0, f.t.size, 10), f.t.size - 1])
    for name in ("t", "q", "tau", "s", "xi"):
        np.testing.assert_array_equal(getattr(r, name), getattr(f, name)[idx], err_msg=name)
    assert run_summary(r, thin_cfg) == run_summary(f, cfg)


def test_memory_that_will_not_fit_is_refused_before_allocating():
    from fosmc.errors import ConfigError

    with pytest.raises(ConfigError, match=r"sim.t_final = 1e\+07 s .* needs about .* GiB.*sim.log_every"):
        run(load_config("paper", {"sim.t_final": 1e7}))


def test_the_python_driven_engine_thins_the_same_way():
    require("mujoco")
    from pathlib import Path

    cfg = load_config(Path(__file__).parent.parent / "examples" / "arm3" / "config.toml", {"sim.t_final": 0.3})
    full = run(cfg)
    thin_cfg = cfg.with_overrides({"sim.log_every": 7})
    r = run(thin_cfg)
    assert r.info.engine == "python"
    idx = np.unique(np.r_[np.arange(0, full.t.size, 7), full.t.size - 1])
    for name in ("t", "q", "tau", "s", "xi"):
        np.testing.assert_array_equal(getattr(r, name), getattr(full, name)[idx], err_msg=name)
    assert run_summary(r, thin_cfg) == run_summary(full, cfg)


def test_a_huge_study_is_planned_lazily():
    from fosmc.sweep import count, iter_plan

    spec = StudySpec(n=10**7, random={"uncertainty.seed": {"integers": [0, 10**9]}})
    assert count(spec) == 10**7
    t0 = time.perf_counter()
    first = next(iter_plan(spec))
    assert time.perf_counter() - t0 < 5 and first.run_id == plan(spec.model_copy(update={"n": 1}))[0].run_id


def test_an_initial_state_outside_the_joint_limits_warns():
    require("pinocchio")
    from pathlib import Path

    from fosmc.build import build_scenario
    from fosmc.errors import ConfigWarning

    cfg = load_config(Path(__file__).parent.parent / "examples" / "arm3" / "config.toml",
                      {"plant.kind": "pinocchio", "plant.model": str(Path(__file__).parent.parent / "examples" / "arm3"
                                                                     / "arm3.urdf"),
                       "initial.q0": [7.0, 0.0, 0.0], "reference.kind": "constant", "reference.value": [0.0, 0.0, 0.0],
                       "sim.t_final": 0.01})
    with pytest.warns(ConfigWarning, match=r"initial.q0\[0\] = 7 \(joint 'joint1': \[-6.2832, 6.2832\]\)"):
        build_scenario(cfg)


def test_a_table_from_before_study_hashes_resumes_when_its_saved_spec_matches(tmp_path):
    spec = StudySpec(name="legacy", set={"sim.t_final": 0.1}, grid={"controller.sigma4": [5.0, 6.0, 7.0]})
    sweep(spec, tmp_path, workers=1)
    table = tmp_path / "results.parquet"
    df = pd.read_parquet(table)
    df.drop(columns=["study", "study_hash"]).iloc[:2].to_parquet(table, index=False)  # as written before
    (tmp_path / "study.json").write_text(json.dumps(spec.model_dump(mode="json")))
    info = sweep(spec, tmp_path, workers=1)
    assert info["skipped"] == 2 and info["ran"] == 1
    other = spec.model_copy(update={"seed": 5})
    df.drop(columns=["study", "study_hash"]).to_parquet(table, index=False)
    (tmp_path / "study.json").write_text(json.dumps(spec.model_dump(mode="json")))
    with pytest.raises(OutputError, match="holds another study"):
        sweep(other, tmp_path, workers=1)
