"""Gain tuning: resumable Optuna study, best gains written as a runnable config, bad input."""

import pytest

from extras import require

require("optuna")

from fosmc.config import load_config  # noqa: E402
from fosmc.errors import ConfigError  # noqa: E402
from fosmc.outputs import run_summary  # noqa: E402
from fosmc.build import run  # noqa: E402
from fosmc.tune import Objective, tune  # noqa: E402


def test_tune_writes_a_config_whose_objective_is_the_best_and_resumes(tmp_path):
    base = load_config("paper", {"sim.t_final": 0.3})
    obj = Objective(effort=1e-4, chattering=1e-6)
    first = tune(base, tmp_path, trials=4, params=["sigma4", "sigma5"], objective=obj, seed=3)
    assert first["trials"] == 4 and first["complete"] + first["pruned"] == 4
    best = load_config(tmp_path / "best.toml")
    assert best.controller.sigma4 == pytest.approx(first["best_params"]["sigma4"], rel=1e-12)
    assert best.controller.sigma3 == base.controller.sigma3  # untuned gains stay
    assert obj.value(run_summary(run(best), best)) == pytest.approx(first["best_value"], rel=1e-12)
    again = tune(base, tmp_path, trials=2, params=["sigma4", "sigma5"], objective=obj, seed=3)
    assert again["trials"] == 6 and again["best_value"] <= first["best_value"]
    assert (tmp_path / "trials.csv").read_text().count("\n") == 7


def test_diverging_trials_are_pruned_and_reported(tmp_path):
    base = load_config("paper", {"sim.t_final": 0.3, "sim.dt": 1e-3})  # diverges at 0.063 s
    with pytest.raises(ConfigError, match="none of the 2 trials converged"):
        tune(base, tmp_path, trials=2, params=["sigma4"])


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"params": ["kappa"]}, "unknown gain"),
    ({"params": ["beta"], "ranges": {"beta": (0.5, 1.2)}}, r"beta.*1\.0"),
    ({"params": ["sigma3"], "ranges": {"sigma3": (1.0, 0.5)}}, "must be below"),
    ({"trials": 0}, "--trials = 0"),
])
def test_bad_tuning_input_names_the_field(tmp_path, kwargs, match):
    with pytest.raises(ConfigError, match=match):
        tune(load_config("paper", {"sim.t_final": 0.1}), tmp_path, **{"trials": 1, **kwargs})
    with pytest.raises(ConfigError, match="--effort"):
        Objective(effort=-1.0)


# --- robust tuning ------------------------------------------------------------------------------
from fosmc.errors import OutputError  # noqa: E402
from fosmc.tune import TUNING_SEED_BASE, Robustness, score  # noqa: E402

UNCERTAIN = {"uncertainty.mass": 0.3, "uncertainty.inertia": 0.3}


def test_robust_tuning_avoids_the_nominal_optimum_that_diverges_under_uncertainty(tmp_path):
    """sigma3 near 1 is the nominal optimum (lowest RMS) and diverges on plants lighter than
    the model; scored over draws with max_diverged = 0 the search keeps away from it."""
    space = {"params": ["sigma3"], "ranges": {"sigma3": (0.6, 1.0)}, "trials": 10, "seed": 1}
    nominal = load_config("paper", {"sim.t_final": 2.0})
    uncertain = nominal.with_overrides(UNCERTAIN)
    robust = Robustness(draws=8)
    tune(nominal, tmp_path / "n", **space)
    tune(uncertain, tmp_path / "r", robust=robust, **space)
    picked = {k: load_config(tmp_path / k / "best.toml").controller.sigma3 for k in ("n", "r")}
    assert picked["r"] < picked["n"]
    fragile, info_n = score(load_config(tmp_path / "n" / "best.toml").with_overrides(UNCERTAIN), robust=robust)
    sturdy, info_r = score(load_config(tmp_path / "r" / "best.toml"), robust=robust)
    assert fragile is None and info_n["diverged"] > 0  # the nominal optimum diverges on some draws
    assert sturdy is not None and info_r["diverged"] == 0


def test_robust_tuning_resumes_and_best_toml_gives_its_objective_back(tmp_path):
    base = load_config("paper", {"sim.t_final": 0.5, **UNCERTAIN})
    obj, robust = Objective(effort=1e-4), Robustness(draws=3, aggregate="cvar", cvar_alpha=0.5, max_diverged=0.34)
    first = tune(base, tmp_path, trials=3, params=["sigma4", "sigma5"], objective=obj, robust=robust, workers=2)
    again = tune(base, tmp_path, trials=2, params=["sigma4", "sigma5"], objective=obj, robust=robust, workers=2)
    assert again["trials"] == 5 and again["best_value"] <= first["best_value"]
    value, _ = score(load_config(tmp_path / "best.toml"), obj, robust)
    assert value == pytest.approx(again["best_value"], rel=1e-12)
    import json

    saved = json.loads((tmp_path / "tune.json").read_text())
    assert saved["tuning_seeds"] == [TUNING_SEED_BASE + i for i in range(3)]
    assert saved["robustness"]["aggregate"] == "cvar"
    with pytest.raises(OutputError, match="was scored with"):  # other scoring, same study: refused
        tune(base, tmp_path, trials=1, params=["sigma4", "sigma5"], objective=obj, robust=Robustness(draws=2))


def test_draw_aggregates():
    v = [3.0, 1.0, 8.0, 2.0, 5.0, 4.0, 7.0, 6.0]
    assert Robustness(draws=8).combine(v) == 4.5
    assert Robustness(draws=8, aggregate="worst").combine(v) == 8.0
    assert Robustness(draws=8, aggregate="cvar", cvar_alpha=0.25).combine(v) == 7.5
    assert Robustness(draws=8, aggregate="cvar", cvar_alpha=0.01).combine(v) == 8.0  # at least one draw


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"draws": -1}, r"--draws = -1"), ({"aggregate": "median"}, r"--objective = 'median'"),
    ({"max_diverged": 1.0}, r"--max-diverged = 1.0"), ({"cvar_alpha": 0.0}, r"--cvar-alpha = 0.0"),
])
def test_bad_robustness_names_the_option(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        Robustness(**kwargs)


def test_draws_need_an_uncertainty(tmp_path):
    with pytest.raises(ConfigError, match=r"--draws needs an uncertainty"):
        tune(load_config("paper", {"sim.t_final": 0.1}), tmp_path, trials=1, robust=Robustness(draws=2))


def test_every_law_tunes_its_own_gains(tmp_path):
    base = load_config("paper", {"sim.t_final": 0.3, "controller.kind": "ctc"})
    res = tune(base, tmp_path, trials=2)
    assert set(res["best_params"]) == {"ctc_kp", "ctc_kd"}
    assert load_config(tmp_path / "best.toml").controller.model_dump()["ctc_kp"] == pytest.approx(res["best_params"]["ctc_kp"])
    with pytest.raises(ConfigError, match=r"unknown gain\(s\) \['sigma3'\] of controller.kind = 'ctc'"):
        tune(base, tmp_path / "x", trials=1, params=["sigma3"])
    with pytest.raises(ConfigError, match=r"tune --range ntsm_k=-1.0,2.0: controller.ntsm_k = -1.0 is out of range"):
        tune(base.with_overrides({"controller.kind": "ntsm"}), tmp_path / "y", trials=1, params=["ntsm_k"],
             ranges={"ntsm_k": (-1.0, 2.0)})


def test_effort_budget_makes_a_trial_infeasible():
    from fosmc.tune import Objective, score

    with pytest.raises(ConfigError, match="--effort-budget"):
        Objective(chattering_budget=0.0)
    cfg = load_config("paper", {"sim.t_final": 1.5})  # past metrics.transient (1 s): the index is measured
    value, details = score(cfg, Objective())
    assert value is not None and details["chattering"] > 0
    tight = Objective(chattering_budget=details["chattering"] / 2)
    value, over = score(cfg, tight)
    assert value is None and "over the effort budget" in over["reason"] and over["sum_rms"] == details["sum_rms"]
    assert score(cfg, Objective(chattering_budget=details["chattering"] * 2))[0] is not None
    short = load_config("paper", {"sim.t_final": 0.3})  # no chattering index: not checked against the budget
    assert score(short, Objective(chattering_budget=1e-9))[0] is not None
