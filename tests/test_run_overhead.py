"""What makes a study's short runs cheap keeps every run what it was: a config loaded from a
validated base (only the tables an override touches validated again) equals the whole file
validated with the overrides set (the independent path below, as fosmc did it before), with the
same errors and warnings; controllers built once per process for equal inputs run the same bits
as fresh ones; runs sent to worker processes in batches come back complete and unchanged."""

from __future__ import annotations

import copy
import tomllib
import warnings
from importlib import resources

import numpy as np
import pytest

from fosmc import build
from fosmc.build import build_scenario, run
from fosmc.config import (Config, ConfigError, _format_validation, _set_dotted, builtin_names, load_config,
                          resolve_controller)
from fosmc.controllers import registry
from fosmc.many import BatchSize, Job, RunRecord, iter_runs
from pydantic import ValidationError


def _whole(data: dict, overrides: dict) -> tuple[Config | None, str | None, list[str]]:
    """The independent path: every table of ``data`` with the overrides set, validated at once;
    (config, error message, warnings)."""
    data = copy.deepcopy(data)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            for key, value in overrides.items():
                _set_dotted(data, key, value)
            cfg = Config.model_validate(data)
            if cfg.plant.kind != "two_link" and not cfg.plant.model:
                raise ConfigError(f"plant.model is required for plant.kind = {cfg.plant.kind!r} "
                                  f"(a {'URDF' if cfg.plant.kind == 'pinocchio' else 'MJCF'} path)")
        except ValidationError as err:
            return None, _format_validation(err), []
        except ConfigError as err:
            return None, str(err), []
    notes = [str(w.message) for w in caught]  # (none: the checks below are what the validators warned about)
    if cfg.plant.kind == "two_link" and cfg.plant.gravity is not None:
        notes.append("plant.gravity has no effect on the closed-form two_link arm (it uses plant.g)")
    if message := resolve_controller(dict(data.get("controller", {})))[1]:
        notes.append(message)
    return cfg, None, notes


def _loaded(source, overrides: dict) -> tuple[Config | None, str | None, list[str]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            cfg = load_config(source, overrides)
        except ConfigError as err:
            return None, str(err), []
    return cfg, None, [str(w.message) for w in caught]


OVERRIDES = [
    {},
    {"sim.t_final": 0.5, "uncertainty.seed": 3, "uncertainty.payload_mass": 0.2},
    {"controller.kind": "aftfosmc", "controller.sigma3": 0.3},
    {"controller.beta": 0.9, "plant.masses": [0.9, 2.7], "initial.q0": [0.1, 0.2]},
    {"plant.gravity": [0.0, 0.0, -9.81]},  # a warning from the plant's table
    {"name": "x", "seed": 4, "description": "d"},
    {"sim": {"dt": 1e-3, "t_final": 1.0}},  # a whole table
    # errors: in a touched table, in a key, across tables, in the top level
    {"sim.dt": -1.0},
    {"controller.sigma1": -1.0},
    {"controller.betta": 0.9},
    {"foo.bar": 1},
    {"sim.nope": 1},
    {"seed": "x"},
    {"sim.t_final": 0.5, "metrics.transient": 2.0},
    {"sim.noise_q": 0.1, "sensor.noise_q": 0.2},
    {"plant.kind": "pinocchio"},
    {"sim": 3},
    {"sim.dt.x": 1},
    {"initial.q0": "a"},
    *({"controller.kind": kind} for kind in registry.BUILTIN),
]


@pytest.mark.parametrize("name", builtin_names())
def test_a_config_from_the_validated_base_equals_the_whole_file_validated(name):
    data = tomllib.loads(resources.files("fosmc.configs").joinpath(f"{name}.toml").read_text())
    for overrides in OVERRIDES:
        for _ in range(2):  # the first load validates the base, the second reuses it
            want, got = _whole(data, overrides), _loaded(name, overrides)
            assert got[1] == want[1], overrides
            assert got[2] == want[2], overrides
            if want[0] is not None:
                assert got[0] == want[0] and got[0].to_dict() == want[0].to_dict(), overrides
                assert got[0].model_fields_set == want[0].model_fields_set
                assert got[0].warnings == want[0].warnings


def test_a_file_that_is_fixed_by_its_overrides_and_a_file_that_changes(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[sim]\ndt = -1.0\n[plant]\nkind = 'pinocchio'\nmodel = 'arm.urdf'\n")
    with pytest.raises(ConfigError, match=r"sim.dt = -1.0"):
        load_config(path)
    cfg = load_config(path, {"sim.dt": 1e-3})
    assert cfg.sim.dt == 1e-3 and cfg.plant.model == str(tmp_path / "arm.urdf")  # relative to the file
    path.write_text("[sim]\ndt = 2e-3\n")
    assert load_config(path).sim.dt == 2e-3  # the new text, not the first one
    assert load_config(path, {"sim.t_final": 1.0}).sim.dt == 2e-3


def test_with_overrides_revalidates_only_what_it_touches_and_equals_the_whole_path():
    base = load_config("hardware")
    for overrides in OVERRIDES:
        want = _whole(base.to_dict(), overrides)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                got, error = base.with_overrides(overrides), None
            except ConfigError as e:
                got, error = None, str(e)
        assert error == want[1], overrides
        if got is not None:
            assert got == want[0] and [str(w.message) for w in caught] == want[2], overrides
    cfg = base.with_overrides({"sim.t_final": 1.0})
    assert cfg.controller is base.controller and cfg.plant is base.plant  # untouched tables are reused


def test_equal_inputs_share_one_controller_and_run_the_same_bits():
    overrides = {"sim.t_final": 0.05, "uncertainty.mass": 0.3, "uncertainty.seed": 1}
    a = build_scenario(load_config("paper", overrides))
    b = build_scenario(load_config("paper", {**overrides, "uncertainty.seed": 2}))  # another plant
    assert b.controller is a.controller
    assert build_scenario(load_config("paper", {**overrides, "controller.beta": 0.9})).controller is not a.controller
    assert build_scenario(load_config("paper", {**overrides, "sim.t_final": 0.06})).controller is not a.controller
    assert build_scenario(load_config("paper", {**overrides, "controller.nominal_masses": [0.5, 1.2]})).controller \
        is not a.controller
    shared = run(load_config("paper", overrides))
    build._CONTROLLERS.clear()
    fresh = run(load_config("paper", overrides))
    for name in ("q", "dq", "tau", "s", "xi"):
        np.testing.assert_array_equal(getattr(shared, name), getattr(fresh, name))


def test_the_resolved_controller_table_follows_the_registry():
    from fosmc.controllers.ctc import ComputedTorque

    class Renamed(ComputedTorque):
        kind = "ctc_renamed"

    table = {"kind": "ctc_renamed"}
    with pytest.raises(ConfigError, match="ctc_renamed"):
        resolve_controller(table)
    registry.register(Renamed)
    try:
        assert resolve_controller(table)[0]["kind"] == "ctc_renamed"
    finally:
        registry.unregister("ctc_renamed")
    with pytest.raises(ConfigError, match="ctc_renamed"):
        resolve_controller(table)


def test_batch_size_follows_the_mean_run_time():
    size = BatchSize(seconds=0.05, largest=256)
    assert size.next() == 1  # nothing measured yet
    rec = lambda w: RunRecord(0, "", {}, "ok", "", (), w, None)  # noqa: E731
    size.seen([rec(0.002)] * 4)
    assert size.next() == 25
    size.seen([rec(1.0)])
    assert size.next() == 1  # slow runs: one at a time
    fast = BatchSize(seconds=0.05, largest=256)
    fast.seen([rec(1e-6)] * 10)
    assert fast.next() == 256


def test_runs_sent_in_batches_come_back_complete_and_unchanged():
    jobs = [Job(base="paper", overrides={"sim.t_final": 0.01 + 0.001 * (i % 3), "uncertainty.mass": 0.3,
                                         "uncertainty.seed": i}, key=f"r{i}") for i in range(60)]
    serial = {r.index: r for r in iter_runs(jobs, backend="serial")}
    batched = {r.index: r for r in iter_runs(jobs, backend="processes", workers=2) if r is not None}
    assert sorted(batched) == list(range(60))
    for i, r in serial.items():
        got = batched[i]
        assert (got.key, got.status, got.message, got.warnings) == (r.key, r.status, r.message, r.warnings)
        assert got.summary == r.summary
