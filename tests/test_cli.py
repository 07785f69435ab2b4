import json

import pytest
from click.testing import CliRunner

from fosmc.cli import main
from fosmc.result import Result

COMMANDS = [[], ["run"], ["reproduce"], ["config"], ["config", "show"], ["config", "list"], ["model"], ["model", "inspect"], ["sweep"], ["claims"], ["tune"]]


@pytest.mark.parametrize("cmd", COMMANDS, ids=lambda c: " ".join(c) or "fosmc")
def test_every_command_has_help_with_an_example(cmd):
    res = CliRunner().invoke(main, [*cmd, "--help"])
    assert res.exit_code == 0
    assert "Example" in res.output and "fosmc " in res.output.split("Example")[1]


def test_run_writes_result_summary_and_plots(tmp_path):
    out = tmp_path / "run"
    res = CliRunner().invoke(main, ["run", "paper", "--set", "sim.t_final=0.3", "--set", "controller.kind=aftfosmc",
                                    "--out", str(out)])
    assert res.exit_code == 0, res.output
    s = json.loads((out / "summary.json").read_text())
    for key in ("e_rms", "sum_rms", "settling_time", "tau_peak", "tau_rms", "chattering", "xi_final", "t1_bound"):
        assert key in s
    assert len(s["e_rms"]) == 2 and s["t1_bound"] is None
    assert (out / "errors.png").stat().st_size > 10_000 and (out / "torque_1.png").exists()
    r = Result.load(out)
    assert r.info.config["controller"]["kind"] == "aftfosmc"
    assert "kind = \"aftfosmc\"" in (out / "config.toml").read_text()


def test_run_with_a_bad_key_fails_clearly(tmp_path):
    res = CliRunner().invoke(main, ["run", "paper", "--set", "controller.sigma9=1", "--out", str(tmp_path / "x")])
    assert res.exit_code == 2
    assert "controller.sigma9: unknown key" in res.output


@pytest.mark.filterwarnings("ignore::fosmc.errors.StepSizeWarning")
def test_diverging_run_saves_the_partial_result(tmp_path):
    out = tmp_path / "div"
    res = CliRunner().invoke(main, ["run", "paper", "--set", "sim.dt=1e-3", "--set", "sim.max_abs_torque=1e7",
                                    "--set", "sim.t_final=1.0", "--out", str(out)])
    assert res.exit_code == 1
    assert "simulation diverged at t =" in res.output and "partial result saved" in res.output
    r = Result.load(out)
    assert r.status == "diverged" and r.t[-1] < 1.0
    assert json.loads((out / "summary.json").read_text())["status"] == "diverged"


def test_config_show_and_list():
    runner = CliRunner()
    res = runner.invoke(main, ["config", "show", "paper", "--set", "controller.beta=0.9"])
    assert res.exit_code == 0 and "beta = 0.9" in res.output and "[controller]" in res.output
    res = runner.invoke(main, ["config", "list"])
    assert res.exit_code == 0 and [line.split()[0] for line in res.output.splitlines()] == ["hardware", "paper"]
    res = runner.invoke(main, ["config", "show", "nope"])
    assert res.exit_code == 2 and "neither a file nor a built-in config" in res.output


def test_tune_and_sweep_from_the_command_line(tmp_path):
    res = CliRunner().invoke(main, ["tune", "paper", "--set", "sim.t_final=0.2", "--out", str(tmp_path / "t"),
                                    "--trials", "2", "--param", "sigma5", "--range", "sigma5=50,150"])
    assert res.exit_code == 0, res.output
    assert "2 trials in the study" in res.output and (tmp_path / "t" / "best.toml").is_file()
    bad = CliRunner().invoke(main, ["tune", "paper", "--out", str(tmp_path / "b"), "--range", "sigma5=50"])
    assert bad.exit_code == 2 and "expected GAIN=LO,HI" in bad.output
    res = CliRunner().invoke(main, ["tune", "paper", "--set", "controller.kind=sta", "--set", "sim.t_final=0.2",
                                    "--set", "uncertainty.mass=0.3", "--draws", "2", "--objective", "worst",
                                    "--trials", "2", "--workers", "2", "--out", str(tmp_path / "r")])
    assert res.exit_code == 0, res.output
    assert "sta_k1" in res.output and (tmp_path / "r" / "tune.json").is_file()
    bad = CliRunner().invoke(main, ["tune", "paper", "--draws", "2", "--out", str(tmp_path / "b2")])
    assert bad.exit_code == 2 and "--draws needs an uncertainty" in bad.output
    res = CliRunner().invoke(main, ["sweep", "beta", "--set", 'study.set={"sim.t_final"=0.1}', "--set",
                                    "study.grid={\"controller.beta\"=[0.9]}", "--workers", "1", "--out", str(tmp_path / "s")])
    assert res.exit_code == 0, res.output
    assert "1 runs done, 0 already in" in res.output
    res = CliRunner().invoke(main, ["sweep", "nostudy", "--out", str(tmp_path / "x")])
    assert res.exit_code == 2 and "neither a file nor a built-in study" in res.output


def test_an_internal_error_prints_its_traceback_asks_for_a_report_and_exits_3(monkeypatch, tmp_path):
    import fosmc.config

    def broken(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(fosmc.config, "load_config", broken)
    res = CliRunner().invoke(main, ["run", "paper", "--out", str(tmp_path / "x")])
    assert res.exit_code == 3
    assert "Traceback" in res.output and "RuntimeError: boom" in res.output
    assert "this is a bug in fosmc" in res.output


def test_help_states_the_exit_codes():
    res = CliRunner().invoke(main, ["--help"])
    for line in ("1  a run diverged", "2  bad input", "3  an internal error", "130 interrupted"):
        assert line in res.output


def test_run_draws_its_plots_when_it_cannot_fork(tmp_path):
    """Another thread running (as a Dask client leaves one): no plot worker is forked, and the
    plots are drawn in the process instead of silently missing."""
    import threading

    stop = threading.Event()
    other = threading.Thread(target=stop.wait, daemon=True)
    other.start()
    try:
        res = CliRunner().invoke(main, ["run", "paper", "--set", "sim.t_final=0.2", "--out", str(tmp_path / "run")])
    finally:
        stop.set()
        other.join()
    assert res.exit_code == 0, res.output
    assert (tmp_path / "run" / "errors.png").stat().st_size > 10_000 and (tmp_path / "run" / "torque_2.png").exists()
