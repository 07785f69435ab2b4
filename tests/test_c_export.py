"""The exported C controller is the simulated one: compiled with the system C compiler (C99,
every warning an error, double and float), loaded through ctypes and fed step by step what the
simulated controller read in a `fosmc run` (the logged state; on `hardware` the one-period-old,
quantised q with dq = NULL), its torques equal the run's for every built-in law, explicit and
implicit, on the paper arm, `hardware` and a 6-DOF URDF arm; closed with fosmc's plant it
tracks as the simulation does (float too); and what it cannot express is refused."""

import json
import warnings
import subprocess
import sys

import numpy as np
import pytest

from extras import EXAMPLES, require_compiler
from fosmc.build import build_scenario, run
from fosmc.c_export import FILES, export_c
from fosmc.c_library import STRICT_FLAGS, CLibrary, closed_loop, compile_objects, recorded_inputs
from fosmc.config import load_config
from fosmc.errors import ConfigError, DivergenceError, OutputError, StepSizeWarning

LAWS = [("afoifxtsm", "explicit"), ("afoifxtsm", "implicit"), ("foifxtsm", "explicit"), ("foifxtsm", "implicit"),
        ("ablation", "explicit"), ("ablation", "implicit"), ("fxtsm", "explicit"), ("fxtsm", "implicit"),
        ("aftfosmc", "explicit"), ("aftfosmc", "implicit"), ("ctc", None), ("smc", None), ("ntsm", None),
        ("asmc", None), ("sta", "explicit"), ("sta", "implicit"), ("asta", "explicit"), ("asta", "implicit")]
ARM6 = str(EXAMPLES / "arm6" / "config.toml")
ARM6_URDF = {"plant.kind": "pinocchio", "plant.model": str(EXAMPLES / "arm6" / "arm6.urdf")}
CONFIGS = {"paper": ("paper", {}), "hardware": ("hardware", {}), "arm6": (ARM6, ARM6_URDF), "arm6-mjcf": (ARM6, {})}
TOLERANCE = 1e-9  # relative to the run's largest |tau| per joint


@pytest.fixture(scope="module", autouse=True)
def _compiler():
    require_compiler()


def _config(name, kind=None, discretization=None, **over):
    source, base = CONFIGS[name]
    law = {} if kind is None else {"controller": {"kind": kind, **({"discretization": discretization}
                                                                  if discretization else {})}}
    return load_config(source, {**base, **law, **over})


def _run(cfg):
    try:
        with warnings.catch_warnings():  # the explicit laws at 1 kHz: the warning is what the replay shows
            warnings.simplefilter("ignore", StepSizeWarning)
            return run(cfg)
    except DivergenceError as e:  # the explicit laws on `hardware`: the replay covers the partial run
        return e.result


def _replay_error(cfg, tmp_path):
    export_c(cfg, tmp_path / "c")
    lib = CLibrary.build(tmp_path / "c", out_dir=tmp_path)
    r = _run(cfg)
    tau, tau_cmd, bad = lib.replay(*recorded_inputs(cfg, r))
    assert bad is None
    ref = r.tau[: tau.shape[0]]
    assert np.all(np.isfinite(tau))
    return float((np.abs(tau - ref) / np.abs(ref).max(axis=0)).max()), tau_cmd, r


@pytest.mark.parametrize("name", ["paper", "hardware", "arm6", "arm6-mjcf"])
@pytest.mark.parametrize("real", ["double", "float"])
def test_exports_compile_warning_free(name, real, tmp_path):
    out = tmp_path / "c"
    export_c(_config(name), out)
    assert sorted(p.name for p in out.iterdir()) == sorted(FILES)
    compile_objects(out, real=real, out=tmp_path / "obj")  # raises on any warning (-Werror), names the command
    assert (tmp_path / "obj" / "fosmc_controller.o").is_file()


@pytest.mark.parametrize("kind,discretization", LAWS)
@pytest.mark.parametrize("name", ["paper", "hardware"])
def test_replayed_inputs_give_the_runs_torques(name, kind, discretization, tmp_path):
    err, _, _ = _replay_error(_config(name, kind, discretization), tmp_path)
    assert err <= TOLERANCE


@pytest.mark.slow
@pytest.mark.parametrize("kind,discretization", LAWS)
def test_replayed_inputs_give_the_runs_torques_on_a_six_joint_urdf_arm(kind, discretization, tmp_path):
    err, _, r = _replay_error(_config("arm6", kind, discretization), tmp_path)
    assert r.tau.shape == (50001, 6)  # the whole run
    assert err <= TOLERANCE


FEATURES = {  # what a config can switch on, each replayed over a short run
    "gl": ("paper", {"controller.fractional_method": "gl"}),
    "gl-implicit": ("paper", {"controller.fractional_method": "gl", "controller.discretization": "implicit"}),
    "oustaloup": ("paper", {"controller.fractional_method": "oustaloup"}),
    "gl-window": ("paper", {"controller.fractional_method": "gl-window", "controller.fractional_memory": 0.003}),
    "gl-window-implicit": ("hardware", {"controller.fractional_method": "gl-window",
                                        "controller.fractional_memory": 0.05}),
    "oustaloup-implicit": ("paper", {"controller.fractional_method": "oustaloup", "controller.discretization": "implicit"}),
    "aftfosmc-gl-implicit": ("paper", {"controller.kind": "aftfosmc", "controller.fractional_method": "gl",
                                       "controller.discretization": "implicit"}),
    "caputo": ("paper", {"controller.caputo": True}),
    "sat": ("paper", {"controller.switching": "sat", "controller.boundary_layer": 0.01}),
    "tanh": ("paper", {"controller.switching": "tanh", "controller.boundary_layer": 0.01}),
    "rate-limit": ("paper", {"actuator.torque_limit": 500.0, "actuator.rate_limit": 2e6}),
    "constant": ("paper", {"reference.kind": "constant", "reference.value": [1.0, 1.5]}),
    "sinusoid": ("paper", {"reference.kind": "sinusoid", "reference.offset": [0.5, 1.5],
                           "reference.amplitude": [0.2, 0.3], "reference.frequency": [2.0, 3.0],
                           "reference.phase": [0.0, 1.0]}),
    "quintic": ("paper", {"reference.kind": "quintic", "reference.start": [0.5, 2.0], "reference.goal": [1.0, 1.0],
                          "reference.t0": 0.1, "reference.duration": 0.3}),
    "waypoints": ("paper", {"reference.kind": "waypoints", "reference.times": [0.0, 0.2, 0.5],
                            "reference.positions": [[0.5, 2.0], [0.8, 1.5], [1.0, 1.0]]}),
    "difference": ("hardware", {"estimator": {"kind": "difference", "cutoff": 50.0}}),
    "kalman": ("hardware", {"estimator": {"kind": "kalman", "accel_noise": 0.3}}),
    "eso-no-prediction": ("hardware", {"estimator.predict_delay": False}),
    "levant": ("hardware", {"estimator": {"kind": "levant", "lipschitz": 50.0}}),
    "clip-kick-no-governor": ("hardware", {"controller.box_projection": "clip", "controller.startup": "kick",
                                           "controller.governor_acceleration": 0.0, "controller.adapt_leakage": 0.5}),
    "delay-2-measured-dq": ("hardware", {"sensor.delay": 2, "sensor.velocity": "measured", "estimator": {}}),
    "nominal-friction": ("paper", {"controller.nominal_viscous": [0.5, 0.2], "controller.nominal_coulomb": [2.0, 1.0],
                                   "controller.nominal_coulomb_smoothing": 0.05}),
    "nominal-friction-sign-urdf": ("arm6", {"controller.nominal_viscous": 0.3, "controller.nominal_coulomb": 0.1}),
    "nominal-friction-tanh-urdf": ("arm6", {"controller.nominal_coulomb": 0.1, "controller.nominal_coulomb_smoothing": 0.02}),
    "ctc-pid-boxed": ("paper", {"controller.kind": "ctc", "controller.ctc_ki": 2e4, "actuator.torque_limit": 40.0}),
    "per-joint-encoders": ("hardware", {"sensor.q_resolution": [2 * 3.141592653589793 / 2**16,
                                                               2 * 3.141592653589793 / 2**12]}),
}


@pytest.mark.parametrize("feature", FEATURES)
def test_every_option_replays_to_the_runs_torques(feature, tmp_path):
    name, over = FEATURES[feature]
    err, _, _ = _replay_error(_config(name, **{"sim.t_final": 0.6, **over}), tmp_path)
    assert err <= TOLERANCE


def test_the_command_and_the_reference_from_the_caller(tmp_path):
    """s.tau_cmd is the law's command (the run's tau_cmd: here the explicit law behind the loop's
    torque box); fosmc_step_ref with the reference's samples gives the built-in reference's torques."""
    from fosmc.references import sample

    cfg = _config("paper", **{"actuator.torque_limit": 300.0, "sim.t_final": 0.5})
    err, tau_cmd, r = _replay_error(cfg, tmp_path)
    assert err <= TOLERANCE
    assert np.abs(r.tau_cmd - r.tau).max() > 1.0  # the box acted: command and torque differ
    np.testing.assert_allclose(tau_cmd, r.tau_cmd, rtol=1e-12, atol=0)
    lib = CLibrary.build(tmp_path / "c", out_dir=tmp_path / "ref")
    qd, dqd, ddqd = sample(build_scenario(cfg).reference, r.t)
    out = np.array([lib.step_ref(t, r.q[k], r.dq[k], qd[k], dqd[k], ddqd[k]) for k, t in enumerate(r.t)])
    np.testing.assert_allclose(out, r.tau, rtol=0, atol=TOLERANCE * 300.0)


def test_status_codes(tmp_path):
    export_c(_config("paper"), tmp_path / "c")
    lib = CLibrary.build(tmp_path / "c", out_dir=tmp_path)
    tau = lib.step(0.0, [0.5, 2.0])  # dq = NULL without an estimator
    assert lib.status == 1 and np.all(tau == 0.0)
    lib.reset()
    lib.step(0.0, [np.nan, 2.0], [0.0, 0.0])
    assert lib.status == 2
    lib.reset()
    tau = lib.step(0.0, [0.5, 2.0], [0.0, 0.0])
    assert lib.status == 0 and np.all(np.isfinite(tau))


def test_closed_loop_on_hardware_tracks_as_the_simulation_in_double_and_converges_in_float(tmp_path):
    cfg = _config("hardware")
    export_c(cfg, tmp_path / "c")
    r = run(cfg)
    late = r.t >= 5.0
    e_sim = np.abs(r.e1[late]).max()
    double = closed_loop(CLibrary.build(tmp_path / "c", out_dir=tmp_path / "d"), cfg)
    np.testing.assert_allclose(double["q"], r.q, rtol=0, atol=1e-9)
    single = closed_loop(CLibrary.build(tmp_path / "c", real="float", out_dir=tmp_path / "f"), cfg)
    e_float = np.abs(single["q"] - single["qd"])[late].max()
    assert np.all(np.isfinite(single["tau"]))
    assert e_float <= 2.0 * e_sim  # converges to the same floor (measured: 1.22e-4 rad against 1.22e-4)


def test_what_the_runtime_cannot_express_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="controller.fractional_method = 'gl-direct'"):
        export_c(_config("paper", **{"controller.fractional_method": "gl-direct"}), tmp_path / "a")
    with pytest.raises(ConfigError, match="plant.dynamics = 'engine'"):
        export_c(_config("arm6", **{"plant.dynamics": "engine"}), tmp_path / "b")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_a_registered_law_is_refused(tmp_path):
    from fosmc.controllers.registry import register, unregister
    from fosmc.controllers.smc import SlidingMode

    class Mine(SlidingMode):
        kind = "mine-for-c"
        label = "mine"

    register(Mine)
    try:
        with pytest.raises(ConfigError, match="controller.kind = 'mine-for-c' is a registered law"):
            export_c(load_config("paper", {"controller.kind": "mine-for-c"}), tmp_path / "c")
    finally:
        unregister("mine-for-c")


def test_the_output_directory_is_written_in_one_step(tmp_path):
    out = tmp_path / "c"
    export_c(_config("paper"), out)
    with pytest.raises(OutputError, match="already holds files"):
        export_c(_config("paper"), out)
    done = export_c(_config("hardware"), out, overwrite=True)
    assert json.loads((out / "export.json").read_text())["config"] == "hardware" == done.info["config"]
    (out / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match="notes.txt"):
        export_c(_config("paper"), out, overwrite=True)
    assert json.loads((out / "export.json").read_text())["config"] == "hardware"


def test_cli(tmp_path):
    cmd = [sys.executable, "-m", "fosmc.cli", "export", "c"]
    ok = subprocess.run([*cmd, "hardware", "--out", str(tmp_path / "h"), "--check"], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    assert "implicit" in ok.stdout and "-Werror" in ok.stdout
    bad = subprocess.run([*cmd, "paper", "--set", "controller.fractional_method=pi-direct", "--out",
                          str(tmp_path / "p")], capture_output=True, text=True)
    assert bad.returncode == 2
    errors = [line for line in bad.stderr.splitlines() if not line.startswith("fosmc: compiling")]  # (a cold cache)
    assert len(errors) == 1 and errors[0].startswith("error: controller.fractional_method = 'pi-direct'")
    assert "-Werror" in STRICT_FLAGS


def test_the_c_loop_example_builds_and_runs_in_real_time(tmp_path):
    """examples/c-loop: `make run` exports the hardware controller, builds the loop warning-free and
    runs it at 1 kHz against its C arm; it tracks as the simulation does."""
    import shutil

    if shutil.which("make") is None:
        pytest.skip("no make")
    src = EXAMPLES / "c-loop"
    work = tmp_path / "c-loop"
    shutil.copytree(src, work, ignore=shutil.ignore_patterns("build", "c-loop"))
    fosmc = [sys.executable, "-m", "fosmc.cli"]
    done = subprocess.run(["make", "run", "SECONDS=3", f"FOSMC={' '.join(fosmc)}"], cwd=work, capture_output=True,
                          text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    out = done.stdout
    assert "fosmc_step: worst" in out and "missed periods" in out
    line = out.split("max |e| for t >= 1.5 s: ")[1].splitlines()[0]  # "5.18e-05 rad, 0.000122 rad; max |tau| ..."
    errors = [float(part.split(" rad")[0]) for part in line.split(";")[0].split(", ")]
    r = run(_config("hardware", **{"sim.t_final": 3.0}))
    np.testing.assert_allclose(errors, np.abs(r.e1[r.t >= 1.5]).max(axis=0), rtol=5e-3)  # printed to 3 digits
