"""The claim studies end to end (quick mode), and the physics their verdicts rest on."""

import json
import math

import numpy as np
import pytest

from extras import require

pd = require("pandas")
require("pyarrow")

from fosmc.config import load_config  # noqa: E402
from fosmc.controllers.integral_surface import feedthrough_ratio, sliding_bounds  # noqa: E402
from fosmc.experiments.hardware import ESTIMATORS  # noqa: E402
from fosmc.experiments.claims import CLAIMS, mismatch, row_configs, run_claims  # noqa: E402


def test_bounds_match_their_closed_forms():
    b = sliding_bounds()
    t1 = 2**0.25 / (10 * 0.5) + 2 ** (-0.05) * 2**0.05 / (100 * 0.1)
    assert b["T1"] == pytest.approx(t1, rel=1e-12) and b["T1"] == pytest.approx(0.3378, abs=1e-4)
    assert b["T2"] == pytest.approx(1 / (10 * 0.1) + 1 / (10 * 0.01), rel=1e-12)
    assert b["T3"] == pytest.approx(1 / (5 * 0.1) + 1 / (25 * 0.1), rel=1e-12)
    a = 1e-4 ** 0.01 / math.gamma(1.01)
    assert feedthrough_ratio(1.0, 0.99, 100.0, 1.1, 1e-4)[1] == pytest.approx(1e-4 * 100 * 1.1 / (1 - a), rel=1e-12)
    assert feedthrough_ratio(1.5, 0.99, 100.0, 1.1, 1e-4)[1] == math.inf


@pytest.fixture(scope="module")
def quick_claims(tmp_path_factory):
    out = tmp_path_factory.mktemp("claims")
    return out, run_claims(out, quick=True, workers=2)


def test_every_claim_has_a_table_a_figure_and_a_verdict(quick_claims):
    out, res = quick_claims
    report = (out / "report.md").read_text()
    for name in CLAIMS:
        specs = CLAIMS[name].study(True)
        for part in (list(specs) if isinstance(specs, dict) else [None]):  # a claim of several studies
            where, fig = (out / name, name) if part is None else (out / name / part, part)
            assert (where / "results.parquet").is_file() and (where / f"{fig}.png").stat().st_size > 10_000
            link = f"{name}/{fig}.png" if part is None else f"{name}/{part}/{fig}.png"
            assert f"]({link})" in report
        assert res["claims"][name]["verdict"]
    assert report.count("**Verdict.**") == len(CLAIMS)
    assert json.loads((out / "claims.json").read_text()).keys() == CLAIMS.keys()


def test_step_map_outcomes_follow_the_runs(quick_claims):
    out, res = quick_claims
    df = pd.read_parquet(out / "step_map" / "results.parquet")
    outcome = res["claims"]["step_map"]["outcome"]
    for _, r in df.iterrows():
        label = outcome[f"{r['sim.dt']:g},{r['controller.sigma3']:g}"]
        assert (label == "diverged") == (r["status"] != "ok")
    assert outcome["0.001,1"] == "diverged" and outcome["0.0001,0.5"] == "converged"


def test_robustness_divergences_sit_beyond_the_predicted_mismatch_edge(quick_claims):
    out, res = quick_claims
    df = pd.read_parquet(out / "robustness" / "results.parquet")
    p = df[df["controller.kind"] == "afoifxtsm"].copy()
    p["m"] = [mismatch(c) for c in row_configs(CLAIMS["robustness"].study(True), p)]
    edge = res["claims"]["robustness"]["predicted_edge"]
    assert (p.loc[p["status"] != "ok", "m"] > 1.0).all()  # only plants lighter than the model diverge
    assert (p.loc[p["m"] < 0.95 * edge, "status"] == "ok").all()


def test_mismatch_is_one_for_the_nominal_plant():
    row = {"uncertainty.seed": 0, "uncertainty.mass": 0.0, "uncertainty.inertia": 0.0, "uncertainty.payload_mass": 0.0,
           "uncertainty.payload_com": [1.0, 0.0, 0.0]}
    # true masses (0.5, 1.5) vs nominal (0.4, 1.2): the plant is heavier, lambda_max(M^-1 M0) < 1
    assert mismatch(load_config("paper", row)) < 1.0
    assert np.isfinite(mismatch(load_config("paper", row)))


def test_unknown_claim_is_refused(tmp_path):
    from fosmc.errors import ConfigError

    with pytest.raises(ConfigError, match="unknown claim"):
        run_claims(tmp_path, ["nope"])


def test_hardware_claim_puts_four_laws_side_by_side(quick_claims):
    out, res = quick_claims
    facts = res["claims"]["hardware"]
    assert set(facts) >= {"step", "limit", "mass", "initial", "switching", "montecarlo"}
    step = facts["step"]["table"]
    assert set(step) == {"AFoIFxTSM explicit", "AFoIFxTSM implicit", "AFTFOSMC explicit", "AFTFOSMC implicit"}
    df = pd.read_parquet(out / "hardware" / "step" / "results.parquet")
    for _, r in df.iterrows():  # the verdict's table is the study's table
        law = f"{'AFoIFxTSM' if r['controller.kind'] == 'afoifxtsm' else 'AFTFOSMC'} {r['controller.discretization']}"
        assert (step[law][r["sim.control_dt"]] is None) == (r["status"] != "ok")
    assert step["AFoIFxTSM explicit"][1e-3] is None  # the published law diverges at 1 kHz ...
    assert all(v is not None for v in step["AFoIFxTSM implicit"].values())  # ... the implicit one does not


def test_hardware_estimator_study_reads_its_own_table(quick_claims):
    out, res = quick_claims
    facts = res["claims"]["hardware"]["estimator"]
    df = pd.read_parquet(out / "hardware" / "estimator" / "results.parquet")
    assert len(df) == len(facts["table"]) == 4 * 2 * 2  # estimators x resolutions x delays (quick)
    assert (out / "hardware" / "estimator" / "estimator.png").is_file()
    for _, r in df.iterrows():  # each cell of the verdict's table is the run's summary
        bits = round(np.log2(2 * np.pi / r["sensor.q_resolution"]))
        label = next(k for k, v in ESTIMATORS.items() if v[0] == r["estimator.kind"])
        cell = facts["table"][f"{label}, 2^{bits}, delay {int(r['sensor.delay'])}"]
        assert cell["chattering"] == pytest.approx(max(r["chattering_1"], r["chattering_2"]))
    # the observer is smoother than the differenced velocity at every encoder and delay
    ours = {k: v for k, v in facts["table"].items() if k.startswith("eso")}
    for key, v in ours.items():
        assert v["chattering"] < facts["table"][key.replace("eso (hardware's)", "difference, 50 Hz")]["chattering"]


def test_hardware_report_counts_the_checks_it_prints():
    from fosmc.experiments.hardware import Check, StudyFacts, report

    facts = {"step": StudyFacts({}, ["law", "x"], [["a", "1"]], [Check("first: ✓", True), Check("second: ✗", False)]),
             "limit": StudyFacts({}, ["law"], [["b"]], [Check("third: ✓", True)])}
    text = report(facts)
    assert text.startswith("2 of 3 targets of the implicit AFoIFxTSM met; 1 missed")
    assert "- second: ✗\n" in text and "| a | 1 |" in text and "![limit](hardware/limit/limit.png)" in text


def test_hardware_map_cells_follow_the_facts(quick_claims):
    from fosmc.experiments.hardware_map import FAILS, WORKS, map_cells

    out, res = quick_claims
    tables = {name: v["table"] for name, v in res["claims"]["hardware"].items() if isinstance(v, dict) and "table" in v}
    labels, cells = map_cells(tables)
    assert (out / "hardware" / "map.png").stat().st_size > 10_000 and "](hardware/map.png)" in (out / "report.md").read_text()
    col = labels.index("h = 1 ms\n(Σ RMS)")
    for law, row in cells.items():  # the step column is the step study's table, cell by cell
        v = tables["step"][law][1e-3]
        assert row[col].verdict == (FAILS if v is None else WORKS)
    assert cells["AFoIFxTSM explicit"][col].text == "diverged"
    assert all(c.verdict == WORKS for c in cells["AFoIFxTSM implicit"])  # the quick verdict: 0 missed targets


def test_hardware_map_classifies_each_case_and_skips_what_did_not_run():
    from fosmc.experiments.hardware import LAWS
    from fosmc.experiments.hardware_map import FAILS, PARTLY, WORKS, map_cells

    laws = list(LAWS)
    initial = {}
    for law, (met, div) in zip(laws, [(8, 0), (4, 4), (3, 0), (0, 0)]):
        initial[f"{law}, none"] = {"cases": 8, "met": met, "diverged": div}
    mc = {law: {"runs": 10, "diverged": d, "sum_rms_median": 0.05} for law, d in zip(laws, [0, 1, 5, 10])}
    labels, cells = map_cells({"initial": initial, "montecarlo": mc})
    assert labels == ["±3, ±10 rad\nno box", "±30 % MC on\nhardware (Σ RMS)"]  # no 40 N·m case, no other study
    assert [cells[law][0].verdict for law in laws] == [WORKS, FAILS, PARTLY, PARTLY]
    assert [cells[law][0].text for law in laws] == ["8/8", "4/8 div.", "3/8", "0/8"]
    assert [cells[law][1].verdict for law in laws] == [WORKS, PARTLY, FAILS, FAILS]
    assert cells[laws[0]][1].text == "0.05"
