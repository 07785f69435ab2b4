import json

import pytest

from fosmc.experiments.paper import RUNS, reproduce

EXPECTED_FILES = ["table3.md", "table3.csv", "table3.json", "report.md", "fig3.json", "chattering.json"] + [
    f"{f}.{ext}" for f in ("fig3", "fig4", "fig5", "fig6a", "fig6b", "fig7", "fig8") for ext in ("png", "pdf")
]


def test_quick_reproduction_writes_every_artifact(tmp_path):
    steps = []
    res = reproduce(tmp_path, t_final=0.3, progress=lambda key, i, n: steps.append(key))
    for name in EXPECTED_FILES:
        assert (tmp_path / name).stat().st_size > 0, name
    assert steps[:len(RUNS)] == [r.key for r in RUNS]
    rows = json.loads((tmp_path / "table3.json").read_text())
    assert set(rows) == {"AFoIFxTSM", "AFTFOSMC"}
    for row in rows.values():
        assert {"e11_rms", "e12_rms", "sum_rms", "e11_rms_printed", "e11_rms_rel_dev"} <= set(row)
    report = (tmp_path / "report.md").read_text()
    assert "row 16" in report and "row 7" in report and "![fig8](fig8.png)" in report
    for spec in RUNS:
        assert (tmp_path / "runs" / spec.key / "summary.json").exists()
    assert res["failures"] == {}


@pytest.mark.slow
def test_full_reproduction_matches_table3(tmp_path):
    res = reproduce(tmp_path)
    p, b = res["table3"]["AFoIFxTSM"], res["table3"]["AFTFOSMC"]
    assert abs(p["e11_rms"] - 0.0079) <= 0.10 * 0.0079
    assert abs(p["e12_rms"] - 0.0136) <= 0.10 * 0.0136
    assert b["e11_rms"] > p["e11_rms"] and b["e12_rms"] > p["e12_rms"]
    assert res["failures"] == {}
    report = (tmp_path / "report.md").read_text()
    assert "within 10 % of the printed e11 and e12 RMS: **yes**" in report
