import re

import pytest

from fosmc.config import Config, builtin_names, config_from_dict, load_config, parse_override, read_toml
from fosmc.controllers import registry
from fosmc.errors import ConfigError

# every law the registry knows, as the error message lists them ('a', 'b' or 'c')
_KINDS = [repr(k) for k in registry.kinds()]
_KNOWN_KINDS = ", ".join(_KINDS[:-1]) + " or " + _KINDS[-1]


def test_builtin_paper_config_is_complete_and_equals_the_defaults():
    assert "paper" in builtin_names()
    cfg = load_config("paper")
    assert cfg.model_dump(exclude={"name", "description"}) == Config().model_dump(exclude={"name", "description"})
    assert cfg.sim.dt == 1e-4 and cfg.sim.t_final == 10.0 and cfg.controller.kind == "afoifxtsm"
    assert cfg.plant.masses == (0.5, 1.5) and cfg.controller.nominal_masses == (0.4, 1.2)


def test_toml_round_trip(tmp_path):
    cfg = load_config("paper", {"controller.beta": 0.9, "plant.masses": [0.9, 2.7]})
    path = tmp_path / "c.toml"
    path.write_text(cfg.to_toml())
    assert load_config(path) == cfg


def test_overrides_parse_toml_values():
    assert parse_override("controller.beta=0.9") == ("controller.beta", 0.9)
    assert parse_override("plant.masses=[0.9, 2.7]") == ("plant.masses", [0.9, 2.7])
    assert parse_override("controller.kind=aftfosmc") == ("controller.kind", "aftfosmc")
    assert parse_override('controller.switching="tanh"') == ("controller.switching", "tanh")
    assert parse_override("controller.caputo=true") == ("controller.caputo", True)
    with pytest.raises(ConfigError, match="expected KEY=VALUE"):
        parse_override("controller.beta")


@pytest.mark.parametrize(("overrides", "match"), [
    ({"controller.betta": 0.9}, r"controller.betta: unknown key \(allowed here: .*beta.*\)"),
    ({"simulation.dt": 1e-3}, r"simulation: unknown key \(allowed here: .*sim.*\)"),
    ({"controller.beta": 1.5}, r"controller.beta = 1.5 is out of range: must satisfy 0.0 < beta < 1.0"),
    ({"controller.gamma2": 0.9}, r"controller.gamma2 = 0.9 is out of range: must satisfy 1.0 < gamma2"),
    ({"controller.kind": "aftfosmc", "controller.mu11": 1.5}, r"controller.mu11 = 1.5 is out of range"),
    ({"controller.kind": "pid"}, re.escape("controller.kind = 'pid': Input should be " + _KNOWN_KINDS)),
    ({"sim.dt": 0}, r"sim.dt = 0: Input should be greater than 0"),
    ({"sim.dt": "fast"}, r"sim.dt = 'fast': Input should be a valid number"),
    ({"plant.masses": [1.0]}, r"plant.masses"),
    ({"controller.switching": "sat"}, r"controller.boundary_layer = 0.0 is out of range"),
])
def test_bad_configs_name_the_key(overrides, match):
    with pytest.raises(ConfigError, match=match):
        load_config("paper", overrides)


def test_unknown_config_source():
    with pytest.raises(ConfigError, match=r"config 'nope' is neither a file nor a built-in config \(.*paper.*\)"):
        read_toml("nope")


def test_invalid_toml_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[sim\ndt = 1")
    with pytest.raises(ConfigError, match="is not valid TOML"):
        load_config(p)


def test_configs_are_frozen():
    cfg = config_from_dict({})
    with pytest.raises(Exception):
        cfg.sim.dt = 1.0  # type: ignore[misc]


def test_plant_defaults_are_the_closed_form_arm_defaults():
    """config.py states the paper arm's defaults itself (it imports no model code); they agree."""
    from fosmc.models import TwoLinkArm

    p, arm = Config().plant, TwoLinkArm()
    assert (p.masses, p.l1, p.r1, p.r2, p.J1, p.J2, p.g, p.m11) == (arm.masses, arm.l1, arm.r1, arm.r2, arm.J1,
                                                                    arm.J2, arm.g, arm.m11)
