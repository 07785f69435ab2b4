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
