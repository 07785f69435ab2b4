"""From a Config to the objects of one run, and the run itself."""

from __future__ import annotations

import functools
import platform
import sys
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from . import __version__
from .config import Config, ControllerConfig
from .controllers import (
    AFTFOSMC, AblationController, AblationGains, Adaptation, AFoIFxTSM, AFTFOSMCGains,
    ControllerOptions, FoIFxTSM, KnownBounds, SurfaceGains,
)
from .disturbances import make_disturbance
from .errors import ConfigError
from .models import TwoLinkArm
from .models.uncertainty import Uncertainty
from .plants import RK4Plant, make_plant
from .references import make_reference
from .result import Result
from .simulate import simulate


def controller_parts(c: ControllerConfig) -> tuple[Any, Any, ControllerOptions]:
    """The (gains, adaptation-or-bounds, options) of ``c.kind``; raises GainError on bad ranges."""
    options = ControllerOptions(c.switching, c.boundary_layer, c.fractional_method, c.caputo, c.soe_tolerance)
    adaptation = Adaptation(c.eta1, c.eta2, c.eta3, tuple(c.xi0))
    if c.kind in ("afoifxtsm", "foifxtsm"):
        gains = SurfaceGains(
            c.sigma1, c.sigma2, c.sigma3, c.alpha1, c.alpha2, c.beta, c.mu1, c.mu2, c.mu11, c.mu22,
            c.sigma4, c.sigma5, c.gamma1, c.gamma2,
        )
        robust = adaptation if c.kind == "afoifxtsm" else KnownBounds(*c.xi)
    elif c.kind == "aftfosmc":
        gains = AFTFOSMCGains(lam=c.mu1, gamma=c.mu11, alpha=c.beta, k1=c.sigma5, k2=c.sigma4, rho=c.gamma1)
        robust = adaptation
    else:
        gains = AblationGains(c.sigma3, c.beta, c.mu1, c.mu11, c.sigma4, c.sigma5, c.gamma1)
        robust = adaptation
    return gains, robust, options


_CLASSES = {"afoifxtsm": AFoIFxTSM, "foifxtsm": FoIFxTSM, "aftfosmc": AFTFOSMC, "ablation": AblationController}


@dataclass(frozen=True)
class Scenario:
    """Everything one run needs, built from a Config."""

    config: Config
    true_model: Any
    plant: Any
    controller: Any
    reference: Any
    disturbance: Any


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


def build_scenario(cfg: Config) -> Scenario:
    true_model, plant, nominal = build_models(cfg)
    gains, robust, options = controller_parts(cfg.controller)
    controller = _CLASSES[cfg.controller.kind](nominal, gains, robust, options, dt=cfg.sim.dt, horizon=cfg.sim.t_final)
    n = true_model.n
    r, d = cfg.reference, cfg.disturbance
    reference = make_reference(r.kind, n, **r.model_dump(exclude={"kind"}))
    disturbance = make_disturbance(d.kind, n, **d.model_dump(exclude={"kind"}))
    return Scenario(cfg, true_model, plant, controller, reference, disturbance)


def versions() -> dict[str, str]:
    import numba
    import scipy

    out = {"fosmc": __version__, "numpy": np.__version__, "scipy": scipy.__version__,
           "numba": numba.__version__, "python": platform.python_version()}
    for name in ("pinocchio", "mujoco"):
        if (mod := sys.modules.get(name)) is not None:
            out[name] = getattr(mod, "__version__", "?")
    return out


def run(cfg: Config, *, progress: Callable[[float], None] | None = None) -> Result:
    """Simulate one config. Raises DivergenceError (with the partial result) if it diverges."""
    sc = build_scenario(cfg)
    meta = {"config": cfg.to_dict(), "seed": cfg.seed, "versions": versions(),
            "label": sc.controller.label, "t1_bound": sc.controller.t1_bound(),
            "joint_names": list(sc.true_model.joint_names)}
    return simulate(
        sc.plant, sc.controller, sc.reference, sc.disturbance,
        dt=cfg.sim.dt, t_final=cfg.sim.t_final, q0=cfg.initial.q0, dq0=cfg.initial.dq0,
        max_abs_state=cfg.sim.max_abs_state, max_abs_torque=cfg.sim.max_abs_torque,
        metadata=meta, progress=progress, disturbance_hold=cfg.disturbance.hold,
        measurement_noise=(cfg.sim.noise_q, cfg.sim.noise_dq), noise_seed=cfg.seed,
    )
