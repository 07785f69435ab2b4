"""A corpus of bad or odd inputs, one per case, across every command: each must end with the
documented exit status (2 for bad input, 1 for a study with failed runs), one ``error:`` line
that names the key, file or option, and no traceback."""

from __future__ import annotations

import os

import pytest
from click.testing import CliRunner

from fosmc.cli import main

pytestmark = pytest.mark.filterwarnings("ignore")

URDF_HEAD = '<?xml version="1.0"?>\n<robot name="bad">\n<link name="world"/>\n'
LINK = ('<link name="{name}"><inertial><origin xyz="0.2 0 0"/><mass value="{mass}"/>'
        '<inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial></link>\n')
JOINT = ('<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
         '<origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="5"/></joint>\n')


def _urdf(kind="revolute", mass=1.0, inertia=0.01) -> str:
    return (URDF_HEAD + LINK.format(name="l1", mass=mass, i=inertia)
            + JOINT.format(name="j1", kind=kind, parent="world", child="l1") + "</robot>\n")


FILES = {
    "binary.toml": b"\x89PNG\r\n\x1a\n\x00\xff\xfe",
    "invalid.toml": b"[sim\ndt = ",
    "quoted.toml": b'[controller]\nalpha1 = "0.9"\n',
    "unknown_table.toml": b"[simulation]\ndt = 1e-4\n",
    "planar.urdf": _urdf("planar").encode(),
    "zero_mass.urdf": _urdf(mass=0.0, inertia=0.0).encode(),
    "position.xml": b"""<mujoco><worldbody><body><joint name="j" type="ball"/>
<geom size="0.1" mass="1"/></body></worldbody></mujoco>""",
    "not_a_model.xml": b"<mujoco><worldbody><oops></worldbody></mujoco>",
    "study_bad_table.toml": b'[study]\nname = "x"\n[other]\na = 1\n',
    "study_unknown.toml": b'[study]\nname = "x"\nbogus = 1\n',
    "study_base.toml": b'[study]\nname = "x"\nbase = "no_such_config"\n',
    "study_grid_value.toml": b'[study]\nname = "x"\n[study.set]\n"sim.t_final" = 0.01\n[study.grid]\n'
                             b'"controller.beta" = [0.9, 1.5]\n',
    "study_huge.toml": b'[study]\nname = "huge"\nn = 100000000\n[study.random]\n'
                       b'"uncertainty.seed" = { integers = [0, 1000000000] }\n',
    "study_small.toml": b'[study]\nname = "small"\n[study.set]\n"sim.t_final" = 0.01\n',
}


def _files(tmp) -> None:
    for name, data in FILES.items():
        (tmp / name).write_bytes(data)
    for name in ("planar", "zero_mass"):
        (tmp / f"{name}.toml").write_text(f'[plant]\nkind = "pinocchio"\nmodel = "{name}.urdf"\n'
                                          '[initial]\nq0 = [0.0]\ndq0 = [0.0]\n[reference]\nkind = "constant"\n'
                                          'value = [0.0]\n[disturbance]\nkind = "none"\n')
    (tmp / "ball.toml").write_text('[plant]\nkind = "mujoco"\nmodel = "position.xml"\n')
    (tmp / "broken_mjcf.toml").write_text('[plant]\nkind = "mujoco"\nmodel = "not_a_model.xml"\n')
    (tmp / "a_file").write_text("x")
    (tmp / "a_dir").mkdir()
    run = tmp / "other_run"
    run.mkdir()
    (run / "result.json").write_text("{}")
    (run / "config.toml").write_text("name = 'another'\n")
    (tmp / "stuff").mkdir()
    (tmp / "stuff" / "notes.txt").write_text("mine")


# --- config keys: every one through `fosmc run` and `fosmc config show` --------------------------
KEY_CASES = [
    ("sim.dt=0", "sim.dt"), ("sim.dt=-1e-4", "sim.dt"), ('sim.dt="1e-4"', "sim.dt"), ("sim.dt=nan", "sim.dt"),
    ("sim.dt=inf", "sim.dt"), ("sim.dt=true", "sim.dt"), ("sim.t_final=0", "sim.t_final"),
    ("sim.t_final=-1", "sim.t_final"), ("sim.t_final=1e9", "sim.log_every"), ("sim.t_final=1e-9", "sim.t_final"),
    ("sim.t_final=5e-5", "sim.t_final"), ("sim.max_abs_state=0", "sim.max_abs_state"),
    ("sim.max_abs_torque=-1", "sim.max_abs_torque"), ("sim.noise_q=-1", "sim.noise_q"),
    ("sim.noise_dq=nan", "sim.noise_dq"), ("sim.noise_seed=-1", "sim.noise_seed"),
    ("sim.log_every=0", "sim.log_every"), ("sim.log_every=1.5", "sim.log_every"), ("sim.bogus=1", "sim.bogus"),
    ("seed=-1", "seed"), ('seed="a"', "seed"), ("seed=1.5", "seed"), ("name=1", "name"), ("bogus=1", "bogus"),
    ("plant.masses=[-0.5, 1.5]", "plant.masses"), ("plant.masses=[0, 1.5]", "plant.masses"),
    ("plant.masses=[1]", "plant.masses"), ("plant.masses=[1, 2, 3]", "plant.masses"),
    ('plant.masses="x"', "plant.masses"), ("plant.l1=-1", "plant.l1"), ("plant.J1=0", "plant.J1"),
    ("plant.g=-9.8", "plant.g"), ('plant.kind="rigid"', "plant.kind"), ('plant.m11="bogus"', "plant.m11"),
    ('plant.kind="pinocchio"', "plant.model"), ('plant.kind="mujoco"', "plant.model"),
    ("plant.gravity=[0, 0]", "plant.gravity"), ('plant.contacts="yes"', "plant.contacts"),
    ('controller.kind="nope"', "controller.kind"), ("controller.kind=3", "controller.kind"),
    ("controller.beta=1.5", "controller.beta"), ("controller.beta=0", "controller.beta"),
    ("metrics.transient=20", "metrics.transient"), ("metrics.transient=10", "sim.t_final"),
    ('controller.beta="0.9"', "controller.beta"), ('controller.alpha1="0.9"', "controller.alpha1"),
    ("controller.alpha1=nan", "controller.alpha1"), ("controller.sigma1=-1", "controller.sigma1"),
    ("controller.sigma9=1", "controller.sigma9"), ("controller.nominal_masses=[0, 1]", "controller.nominal_masses"),
    ('controller.switching="x"', "controller.switching"), ("controller.boundary_layer=-1", "controller.boundary_layer"),
    ("controller.mu11=1.5", "controller.mu11"), ("controller.xi0=[1, 2]", "controller.xi0"),
    ('reference.kind="x"', "reference.kind"), ("reference.duration=0", "reference.duration"),
    ("reference.t0=-1", "reference.t0"), ('reference.offset=["a", 1]', "reference.offset"),
    ('disturbance.kind="x"', "disturbance.kind"), ('disturbance.hold="x"', "disturbance.hold"),
    ('disturbance.amplitude=["a"]', "disturbance.amplitude"), ("uncertainty.mass=1.5", "uncertainty.mass"),
    ("uncertainty.mass=-0.1", "uncertainty.mass"), ("uncertainty.seed=-1", "uncertainty.seed"),
    ("uncertainty.mass_scale=0", "uncertainty.mass_scale"), ("uncertainty.viscous=-1", "uncertainty.viscous"),
    ("initial.q0=[nan, 0]", "initial.q0"), ("initial.q0=[1e300, 0]", "initial.q0"), ("initial.q0=[0]", "initial.q0"),
    ("initial.q0=[]", "initial.q0"), ("initial.dq0=[inf, 0]", "initial.dq0"),
    ("metrics.settle_threshold=0", "metrics.settle_threshold"), ("metrics.transient=-1", "metrics.transient"),
    ("sim.dt.x=1", "sim.dt"), ("noequals", "--set"), ("=1", "--set"),
    ("sim.control_dt=1.5e-4", "sim.control_dt"), ("sim.control_dt=5e-5", "sim.control_dt"),
    ("sim.control_dt=-1e-3", "sim.control_dt"), ("actuator.torque_limit=0", "actuator.torque_limit"),
    ("actuator.torque_limit=-40", "actuator.torque_limit"), ("actuator.torque_limit=[30, -1]", "actuator.torque_limit"),
    ('actuator.torque_limit="40"', "actuator.torque_limit"), ("actuator.torque_limit=[1, 2, 3]", "actuator.torque_limit"),
    ("actuator.bogus=1", "actuator.bogus"),
]


def _key_cases():
    for value, key in KEY_CASES:
        yield pytest.param(["run", "paper", "--set", value, "--out", "{tmp}/out"], 2, key, id=f"run:{value}")
        yield pytest.param(["config", "show", "paper", "--set", value], 2, key, id=f"show:{value}")


# --- files, output directories and the other commands -------------------------------------------
OTHER_CASES = [
    (["run", "{tmp}/binary.toml", "--out", "{tmp}/o"], 2, "binary.toml"),
    (["run", "{tmp}/invalid.toml", "--out", "{tmp}/o"], 2, "invalid.toml"),
    (["run", "{tmp}/quoted.toml", "--out", "{tmp}/o"], 2, "controller.alpha1"),
    (["run", "{tmp}/unknown_table.toml", "--out", "{tmp}/o"], 2, "simulation"),
    (["run", "{tmp}/no_such.toml", "--out", "{tmp}/o"], 2, "no_such.toml"),
    (["run", "{tmp}/a_dir", "--out", "{tmp}/o"], 2, "a_dir"),
    (["run", "{tmp}/planar.toml", "--out", "{tmp}/o"], 2, "JointModelPlanar"),
    (["run", "{tmp}/zero_mass.toml", "--out", "{tmp}/o"], 2, "not positive definite"),
    (["run", "{tmp}/ball.toml", "--out", "{tmp}/o"], 2, "position.xml"),
    (["run", "{tmp}/broken_mjcf.toml", "--out", "{tmp}/o"], 2, "not_a_model.xml"),
    (["config", "show", "{tmp}/binary.toml"], 2, "binary.toml"),
    (["config", "show", "{tmp}/zero_mass.toml"], 2, "not positive definite"),
    (["config", "show", "{tmp}/planar.toml"], 2, "JointModelPlanar"),
    (["config", "show", "nope"], 2, "nope"),
    (["run", "paper", "--out", ""], 2, "--out"),
    (["run", "paper", "--out", "{tmp}/a_file"], 2, "a_file"),
    (["run", "paper", "--out", "/proc/fosmc-out"], 2, "--out"),
    (["run", "paper", "--out", "{tmp}/a_file/below"], 2, "--out"),
    (["run", "paper", "--out", "{tmp}/other_run"], 2, "--overwrite"),
    (["run", "paper", "--out", "{tmp}/stuff"], 2, "--overwrite"),
    (["run", "paper", "--out", "{tmp}/stuff", "--overwrite"], 2, "notes.txt"),
    (["run", "paper", "--out", ".", "--overwrite"], 2, "working directory"),
    (["run", "paper", "--out", "..", "--overwrite"], 2, "working directory"),
    (["run", "paper", "--log-every", "0", "--out", "{tmp}/o"], 2, "--log-every"),
    (["run", "paper", "--log-every", "x", "--out", "{tmp}/o"], 2, "--log-every"),
    (["run", "paper"], 2, "--out"),
    (["sweep", "no_such_study", "--out", "{tmp}/s"], 2, "no_such_study"),
    (["sweep", "{tmp}/binary.toml", "--out", "{tmp}/s"], 2, "binary.toml"),
    (["sweep", "{tmp}/study_bad_table.toml", "--out", "{tmp}/s"], 2, "[study]"),
    (["sweep", "{tmp}/study_unknown.toml", "--out", "{tmp}/s"], 2, "study.bogus"),
    (["sweep", "{tmp}/study_base.toml", "--out", "{tmp}/s"], 2, "study.base"),
    (["sweep", "beta", "--set", "n=1", "--out", "{tmp}/s"], 2, "study."),
    (["sweep", "beta", "--set", "study.n=-1", "--out", "{tmp}/s"], 2, "study.n"),
    (["sweep", "beta", "--set", "study.bogus=1", "--out", "{tmp}/s"], 2, "study.bogus"),
    (["sweep", "beta", "--set", 'study.random={"uncertainty.seed" = {integers = [10, 0]}}', "--set", "study.n=2",
      "--out", "{tmp}/s"], 2, "study.random.uncertainty.seed"),
    (["sweep", "beta", "--set", 'study.random={"plant.l1" = {normal = [1, -1]}}', "--set", "study.n=2",
      "--out", "{tmp}/s"], 2, "study.random.plant.l1"),
    (["sweep", "beta", "--set", 'study.random={"controller.switching" = {choice = []}}', "--set", "study.n=2",
      "--out", "{tmp}/s"], 2, "study.random.controller.switching"),
    (["sweep", "beta", "--set", 'study.random={"plant.l1" = {uniform = [2, 1]}}', "--set", "study.n=2",
      "--out", "{tmp}/s"], 2, "study.random.plant.l1"),
    (["sweep", "beta", "--set", 'study.random={"plant.l1" = {loguniform = [0, 1]}}', "--set", "study.n=2",
      "--out", "{tmp}/s"], 2, "study.random.plant.l1"),
    (["sweep", "beta", "--set", 'study.random={"plant.l1" = {uniform = [0, 1], normal = [0, 1]}}',
      "--set", "study.n=2", "--out", "{tmp}/s"], 2, "study.random.plant.l1"),
    (["sweep", "beta", "--set", 'study.random={"plant.l1" = {}}', "--set", "study.n=2", "--out", "{tmp}/s"], 2,
     "study.random.plant.l1"),
    (["sweep", "beta", "--set", 'study.random={"plant.l1" = {uniform = [0, 1]}}', "--set", "study.n=0",
      "--out", "{tmp}/s"], 2, "study.n"),
    (["sweep", "beta", "--set", 'study.grid={"controller.beta" = []}', "--out", "{tmp}/s"], 2,
     "study.grid.controller.beta"),
    (["sweep", "beta", "--set", 'study.grid={"controller.beta,controller.mu1" = [[0.9]]}', "--out", "{tmp}/s"], 2,
     "study.grid"),
    (["sweep", "beta", "--set", "study.grid=3", "--out", "{tmp}/s"], 2, "study.grid"),
    (["sweep", "beta", "--set", "study.workers=-1", "--out", "{tmp}/s"], 2, "study.workers"),
    (["sweep", "beta", "--workers", "0", "--out", "{tmp}/s"], 2, "--workers"),
    (["sweep", "beta", "--workers", "-2", "--out", "{tmp}/s"], 2, "--workers"),
    (["sweep", "beta", "--out", ""], 2, "--out"),
    (["sweep", "beta", "--out", "{tmp}/a_file"], 2, "a_file"),
    (["sweep", "beta", "--out", "/proc/fosmc-study"], 2, "--out"),
    (["claims", "nonsense", "--out", "{tmp}/c"], 2, "nonsense"),
    (["claims", "--workers", "0", "--out", "{tmp}/c"], 2, "--workers"),
    (["claims", "--out", ""], 2, "--out"),
    (["claims", "--out", "{tmp}/a_file"], 2, "a_file"),
    (["reproduce", "--t-final", "0", "--out", "{tmp}/r"], 2, "--t-final"),
    (["reproduce", "--t-final", "-1", "--out", "{tmp}/r"], 2, "--t-final"),
    (["reproduce", "--t-final", "nan", "--out", "{tmp}/r"], 2, "--t-final"),
    (["reproduce", "--out", ""], 2, "--out"),
    (["reproduce", "--out", "{tmp}/a_file"], 2, "a_file"),
    (["tune", "paper", "--out", "{tmp}/t", "--trials", "0"], 2, "--trials"),
    (["tune", "paper", "--out", "{tmp}/t", "--workers", "0"], 2, "--workers"),
    (["tune", "paper", "--out", "{tmp}/t", "--range", "sigma3=1"], 2, "--range"),
    (["tune", "paper", "--out", "{tmp}/t", "--range", "sigma3=a,b"], 2, "--range"),
    (["tune", "paper", "--out", "{tmp}/t", "--range", "sigma3=1,0.5"], 2, "--range sigma3"),
    (["tune", "paper", "--out", "{tmp}/t", "--range", "sigma1=1,2"], 2, "--range sigma1"),
    (["tune", "paper", "--out", "{tmp}/t", "--param", "bogus"], 2, "bogus"),
    (["tune", "paper", "--out", "{tmp}/t", "--effort", "-1"], 2, "--effort"),
    (["tune", "paper", "--out", "{tmp}/t", "--effort", "nan"], 2, "--effort"),
    (["tune", "paper", "--out", "{tmp}/t", "--chattering", "-1"], 2, "--chattering"),
    (["tune", "paper", "--out", "{tmp}/other_run"], 2, "--out"),
    (["tune", "paper", "--out", ""], 2, "--out"),
    (["tune", "paper", "--out", "{tmp}/t", "--set", "controller.beta=2"], 2, "controller.beta"),
    (["tune", "{tmp}/binary.toml", "--out", "{tmp}/t"], 2, "binary.toml"),
    (["model", "inspect", "{tmp}/no_such.urdf"], 2, "no_such.urdf"),
    (["model", "inspect", "{tmp}/planar.urdf"], 2, "JointModelPlanar"),
    (["model", "inspect", "{tmp}/not_a_model.xml"], 2, "not_a_model.xml"),
    (["model", "inspect", "{tmp}/binary.toml"], 2, "binary.toml"),
    (["model", "inspect", "{tmp}/zero_mass.urdf", "--q", "a"], 2, "--q"),
    (["model", "inspect", "{tmp}/zero_mass.urdf", "--q", "0,0,0"], 2, "--q"),
    (["model", "inspect", "{tmp}/zero_mass.urdf", "--gravity", "1,2"], 2, "--gravity"),
    (["model", "inspect", "{tmp}/zero_mass.urdf", "--dq", "nan"], 2, "--dq"),
    (["sweep", "{tmp}/study_grid_value.toml", "--out", "{tmp}/out"], 2, "study.grid.controller.beta = 1.5"),
    (["sweep", "{tmp}/study_huge.toml", "--out", "{tmp}/out"], 2, "--yes"),
    (["sweep", "beta", "--set", "controller.beta=1.5", "--out", "{tmp}/out"], 2, "controller.beta = 1.5"),
    (["sweep", "{tmp}/study_small.toml", "--out", "{tmp}/out", "--scheduler", "tcp://127.0.0.1:1"], 2, "--scheduler"),
]


def _cases():
    yield from _key_cases()
    for args, code, key in OTHER_CASES:
        yield pytest.param(args, code, key, id=" ".join(a.replace("{tmp}/", "") for a in args))


CASES = list(_cases())


def test_the_corpus_is_large():
    assert len(CASES) >= 150


@pytest.fixture(scope="module")
def tmp(tmp_path_factory):
    path = tmp_path_factory.mktemp("bad")
    _files(path)
    return path


@pytest.mark.parametrize(("args", "code", "key"), CASES)
def test_bad_input_is_one_line_naming_the_key(tmp, tmp_path, args, code, key):
    old = os.getcwd()
    os.chdir(tmp)
    try:  # outputs go to a directory of the case's own
        res = CliRunner().invoke(main, [a.replace("{tmp}/out", str(tmp_path / "out")).replace("{tmp}", str(tmp))
                                        for a in args])
    finally:
        os.chdir(old)
    text = res.output + (res.stderr if res.stderr_bytes is not None else "")
    assert "Traceback" not in text, text
    assert res.exception is None or isinstance(res.exception, SystemExit), repr(res.exception)
    assert res.exit_code == code, text
    assert key in text, text
    errors = [line for line in text.splitlines() if line.startswith(("error:", "Error:"))]
    assert errors, text


def test_model_inspect_names_what_fosmc_run_would_refuse(tmp):
    res = CliRunner().invoke(main, ["model", "inspect", str(tmp / "zero_mass.urdf")])
    assert res.exit_code == 0, res.output
    assert "warning: the link moved by joint 'j1' has no mass" in res.output
    assert "warning: M(q) at this q is not positive definite" in res.output
    (tmp / "servo.xml").write_text('<mujoco><worldbody><body><joint name="j" type="hinge"/><geom size="0.1" mass="1"/>'
                                   '</body></worldbody><actuator><position name="servo" joint="j"/></actuator></mujoco>')
    res = CliRunner().invoke(main, ["model", "inspect", str(tmp / "servo.xml")])
    assert res.exit_code == 0, res.output
    assert "warning:" in res.output and "'servo'" in res.output and "position or velocity servo" in res.output
