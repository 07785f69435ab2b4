"""fosmc export data: a run and a study as CSV, MATLAB .mat and Parquet, read back with pandas and
scipy equal to result.npz; bad input named."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from extras import require

pd = require("pandas")

from scipy.io import loadmat  # noqa: E402

from fosmc.build import run  # noqa: E402
from fosmc.cli import main  # noqa: E402
from fosmc.config import load_config  # noqa: E402
from fosmc.export import UNITS, export_data  # noqa: E402
from fosmc.outputs import write_run  # noqa: E402
from fosmc.result import Result  # noqa: E402


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A hardware run (estimator on: q_hat, dq_hat; a box: tau_cmd) saved as fosmc run saves it."""
    cfg = load_config("hardware", {"sim.t_final": 0.3})
    out = tmp_path_factory.mktemp("export") / "hw"
    write_run(run(cfg), cfg, out, with_plots=False)
    return out, Result.load(out)


def test_mat_holds_every_signal_and_the_run_info(saved, tmp_path):
    out, r = saved
    path = export_data(out, "mat", tmp_path / "hw.mat")
    s = loadmat(path, squeeze_me=True, struct_as_record=False)["fosmc"]
    np.testing.assert_array_equal(s.t, r.t)
    for name in ("q", "dq", "qd", "tau", "tau_cmd", "s", "e2", "xi", "q_hat", "dq_hat"):
        np.testing.assert_array_equal(getattr(s, name), getattr(r, name), err_msg=name)
    assert list(s.joint_names) == r.to_pandas().attrs["joint_names"]
    assert s.units.tau == UNITS["tau"] and s.info.control_dt == r.info.control_dt
    summary = json.loads((out / "summary.json").read_text())
    assert s.summary.sum_rms == summary["sum_rms"]
    assert s.config == (out / "config.toml").read_text()


def test_csv_and_parquet_read_back_equal_to_the_result(saved, tmp_path):
    out, r = saved
    df = r.to_pandas()
    names = r.info.joint_names or ("joint1", "joint2")
    assert list(df.columns[:3]) == ["t", f"q.{names[0]}", f"q.{names[1]}"] and df.attrs["units"]["q"] == UNITS["q"]
    csv = pd.read_csv(export_data(out, "csv", tmp_path / "hw.csv"))
    assert csv.columns[1] == f"q.{names[0]} [{UNITS['q']}]"
    np.testing.assert_array_equal(csv.to_numpy(), df.to_numpy())  # %.17g: exact
    back = pd.read_parquet(export_data(out, "parquet", tmp_path / "hw.parquet"))
    pd.testing.assert_frame_equal(back, df, check_like=False)
    np.testing.assert_array_equal(df[[f"tau.{n}" for n in names]].to_numpy(), r.tau)
    np.testing.assert_array_equal(df[["xi.1", "xi.2", "xi.3"]].to_numpy(), r.xi)


def test_a_study_table_as_mat(tmp_path):
    from fosmc.sweep import StudySpec, sweep

    sweep(StudySpec(name="tiny", set={"sim.t_final": 0.05}, grid={"controller.sigma4": [5.0, 6.0]}), tmp_path / "s",
          workers=1)
    table = pd.read_parquet(tmp_path / "s" / "results.parquet")
    s = loadmat(export_data(tmp_path / "s", "mat", tmp_path / "s.mat"), squeeze_me=True,
                struct_as_record=False)["fosmc"]
    np.testing.assert_array_equal(s.results.sum_rms, table["sum_rms"].to_numpy())
    assert list(s.results.status) == list(table["status"]) and len(s.columns) == len(table.columns)


@pytest.mark.parametrize("args, words", [
    (["--format", "xlsx"], "--format"),
    (["--format", "mat", "--out", "{existing}"], "--overwrite"),
])
def test_bad_export_input_is_one_line(saved, tmp_path, args, words):
    out, _ = saved
    existing = tmp_path / "x.mat"
    existing.write_text("mine")
    res = CliRunner().invoke(main, ["export", "data", str(out), *[a.replace("{existing}", str(existing)) for a in args]])
    assert res.exit_code == 2 and words in res.output and "Traceback" not in res.output
    assert existing.read_text() == "mine"
    res = CliRunner().invoke(main, ["export", "data", str(tmp_path / "nothing"), "--format", "csv"])
    assert res.exit_code == 2
    (tmp_path / "empty").mkdir()
    res = CliRunner().invoke(main, ["export", "data", str(tmp_path / "empty"), "--format", "csv"])
    assert res.exit_code == 2 and "neither a run" in res.output


def test_default_file_sits_beside_the_run(saved):
    out, _ = saved
    res = CliRunner().invoke(main, ["export", "data", str(out), "--format", "parquet", "--overwrite"])
    assert res.exit_code == 0, res.output
    assert (out.parent / "hw.parquet").is_file() and not (out / "hw.parquet").exists()
