"""From a Config to the objects of one run (``build_scenario``), and the run itself (``run``)."""

from __future__ import annotations

import functools
from typing import Any, Callable

import numpy as np

from .config import Config
from .controllers import registry
from .controllers.keys import ControllerKeys
from .disturbances import make_disturbance
from .errors import ConfigError
from .models import TwoLinkArm
from .models.uncertainty import Uncertainty
from .plants import RK4Plant, make_plant
from .references import make_reference
from .result import Result
from .scenario import RunSpec, Scenario


def uncertainty(cfg: Config) -> Uncertainty:
    u = cfg.uncertainty
    vec = lambda x: tuple(float(v) for v in np.atleast_1d(x))  # noqa: E731
    return Uncertainty(
        cfg.seed if u.seed is None else u.seed, u.mass, u.inertia, u.com, vec(u.mass_scale), vec(u.inertia_scale),
        u.payload_mass, tuple(u.payload_com), tuple(u.payload_inertia), vec(u.viscous), vec(u.coulomb),
    )


def model_backend(path: str) -> str:
    """Which library reads a model file: Pinocchio for a .urdf, MuJoCo for anything else (MJCF)."""
    return "pinocchio" if str(path).lower().endswith(".urdf") else "mujoco"


def load_model(path: str, kind: str | None = None, *, gravity=None, contacts: bool = False):
    """A URDF (Pinocchio) or MJCF (MuJoCo) model; ``kind`` 'pinocchio'/'mujoco', or by extension."""
    if (kind or model_backend(path)) == "pinocchio":
        from .models.pinocchio_model import PinocchioModel

        return PinocchioModel.from_urdf(path, gravity=gravity)
    from .models.mujoco_model import MujocoModel

    return MujocoModel.from_mjcf(path, gravity=gravity, contacts=contacts)


def build_models(cfg: Config) -> tuple[Any, Any, Any]:
    """(true model, plant, nominal model) of a config; the true model is the plant's base model
    changed by ``[uncertainty]``, the nominal one is what the controller is built on."""
    p, u = cfg.plant, uncertainty(cfg)
    if p.kind == "two_link":
        base = TwoLinkArm(tuple(p.masses), p.l1, p.r1, p.r2, p.J1, p.J2, p.g, p.m11)
        true_model = base.perturbed(u)
        return true_model, make_plant(true_model), base.with_masses(tuple(cfg.controller.nominal_masses))
    load = functools.partial(load_model, gravity=p.gravity, contacts=p.contacts)
    true_model = load(p.model, p.kind).perturbed(u)
    nominal = load(p.nominal_model) if p.nominal_model else load(p.model, p.kind)
    if nominal.n != true_model.n:
        raise ConfigError(f"plant.nominal_model has {nominal.n} joints, plant.model has {true_model.n}")
    if p.kind == "mujoco":
        from .plants.mujoco_plant import MujocoPlant

        return true_model, MujocoPlant(true_model, cfg.sim.dt), nominal
    return true_model, RK4Plant(true_model), nominal


def build_controller(cfg: Config, nominal) -> Any:
    """The controller of ``cfg.controller.kind`` on ``nominal``, from the keys its law reads."""
    law = registry.get(cfg.controller.kind)
    table = {k: v for k, v in cfg.controller.model_dump().items() if k not in ("kind", "nominal_masses")}
    return law(nominal, **law.from_config(ControllerKeys(table)), dt=cfg.sim.dt, horizon=cfg.sim.t_final)


def run_spec(cfg: Config) -> RunSpec:
    s = cfg.sim
    return RunSpec(dt=s.dt, t_final=s.t_final, q0=tuple(cfg.initial.q0), dq0=tuple(cfg.initial.dq0),
                   max_abs_state=s.max_abs_state, max_abs_torque=s.max_abs_torque, noise_q=s.noise_q,
                   noise_dq=s.noise_dq, noise_seed=cfg.seed, disturbance_hold=cfg.disturbance.hold)


def reference_of(cfg: Config, n: int | None = None):
    """The reference of ``cfg`` (``n`` joints; default: the number of initial angles)."""
    r = cfg.reference
    return make_reference(r.kind, len(cfg.initial.q0) if n is None else n, **r.model_dump(exclude={"kind"}))


def build_scenario(cfg: Config) -> Scenario:
    """Plant, controller, reference, disturbance and run settings of ``cfg``."""
    _, plant, nominal = build_models(cfg)
    controller = build_controller(cfg, nominal)
    n = nominal.n
    d = cfg.disturbance
    disturbance = make_disturbance(d.kind, n, **d.model_dump(exclude={"kind", "hold"}))
    return Scenario(plant, controller, reference_of(cfg, n), disturbance, run_spec(cfg), cfg)


def run(cfg: Config, *, engine: str = "auto", progress: Callable[[float], None] | None = None) -> Result:
    """Simulate one config. Raises DivergenceError (with the partial result) if it diverges."""
    from .simulate import simulate

    return simulate(build_scenario(cfg), engine=engine, progress=progress)
