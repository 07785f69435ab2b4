"""Frozen, validated run configurations, loaded from TOML.

Unknown keys are rejected and every error names its dotted key. Built-in configs (``paper``,
...) live in ``fosmc/configs/*.toml`` and are addressed by name wherever a path is accepted.

One flat ``[controller]`` table serves every ``controller.kind``. The reconstructed baseline
``aftfosmc`` reads the proposed method's gains under SPEC 7.1's mapping: lambda = mu1,
gamma = mu11, alpha = beta, k2 = sigma4, rho = gamma1, k1 = sigma5. ``ablation`` forces
sigma1 = sigma2 = mu2 = 0 and gamma2 = 1. Gains a kind does not use are ignored by it.
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import tomli_w
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from .controllers.gains import Adaptation, KnownBounds, SurfaceGains
from .errors import ConfigError, GainError
from .models.two_link import TwoLinkArm

_G, _A, _B, _ARM = SurfaceGains(), Adaptation(), KnownBounds(), TwoLinkArm()



class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SimConfig(_Strict):
    dt: float = Field(1e-4, gt=0, description="control and integration step (s)")
    t_final: float = Field(10.0, gt=0, description="horizon (s)")
    max_abs_state: float = Field(1e4, gt=0, description="divergence bound on |q| and |dq|")
    max_abs_torque: float = Field(1e9, gt=0, description="divergence bound on |tau|")
    noise_q: float = Field(0.0, ge=0, description="std of the white noise on measured q (rad)")
    noise_dq: float = Field(0.0, ge=0, description="std of the white noise on measured dq (rad/s)")


class PlantConfig(_Strict):
    kind: Literal["two_link", "pinocchio", "mujoco"] = "two_link"
    model: str | None = Field(None, description="URDF (pinocchio) or MJCF (mujoco) path, relative to the config file")
    nominal_model: str | None = Field(None, description="the controller's model if not plant.model (.urdf or .xml)")
    gravity: list[float] | None = Field(None, description="world gravity (m/s^2); default: Pinocchio's / the MJCF's")
    contacts: bool = Field(False, description="keep MuJoCo contacts enabled")
    # the paper's closed-form arm (kind = "two_link")
    masses: tuple[float, float] = _ARM.masses
    l1: float = _ARM.l1
    r1: float = _ARM.r1
    r2: float = _ARM.r2
    J1: float = _ARM.J1
    J2: float = _ARM.J2
    g: float = _ARM.g
    m11: Literal["corrected", "printed"] = "corrected"


class ControllerConfig(_Strict):
    kind: Literal["afoifxtsm", "foifxtsm", "aftfosmc", "ablation"] = "afoifxtsm"
    sigma1: float = _G.sigma1
    sigma2: float = _G.sigma2
    sigma3: float = _G.sigma3
    alpha1: float = _G.alpha1
    alpha2: float = _G.alpha2
    beta: float = _G.beta
    mu1: float = _G.mu1
    mu2: float = _G.mu2
    mu11: float = _G.mu11
    mu22: float = _G.mu22
    sigma4: float = _G.sigma4
    sigma5: float = _G.sigma5
    gamma1: float = _G.gamma1
    gamma2: float = _G.gamma2
    eta1: float = _A.eta1
    eta2: float = _A.eta2
    eta3: float = _A.eta3
    xi0: tuple[float, float, float] = _A.xi0
    xi: tuple[float, float, float] = (_B.xi1, _B.xi2, _B.xi3)
    switching: Literal["sign", "sat", "tanh"] = "sign"
    boundary_layer: float = 0.0
    fractional_method: Literal["soe", "gl", "gl-direct", "pi-direct", "oustaloup"] = "soe"
    caputo: bool = False
    soe_tolerance: float = 1e-8
    nominal_masses: tuple[float, float] = (0.4, 1.2)


class ReferenceConfig(_Strict):
    kind: Literal["paper", "constant", "sinusoid", "quintic"] = "paper"
    value: list[float] | None = None
    offset: list[float] | None = None
    amplitude: list[float] | None = None
    frequency: list[float] | None = None
    phase: list[float] | None = None
    start: list[float] | None = None
    goal: list[float] | None = None
    t0: float = 0.0
    duration: float = 1.0


class DisturbanceConfig(_Strict):
    kind: Literal["paper", "none", "constant", "sinusoid"] = "paper"
    hold: Literal["auto", "stage", "step"] = "auto"
    value: list[float] | None = None
    offset: list[float] | None = None
    amplitude: list[float] | None = None
    frequency: list[float] | None = None
    phase: list[float] | None = None


class UncertaintyConfig(_Strict):
    """How the plant differs from the controller's model (fosmc.models.uncertainty)."""

    seed: int | None = Field(None, description="perturbation seed; default: the config's seed")
    mass: float = Field(0.0, ge=0, lt=1, description="relative half-width of the per-link mass factor")
    inertia: float = Field(0.0, ge=0, lt=1, description="relative half-width of the per-link inertia factor")
    com: float = Field(0.0, ge=0, description="half-width of the per-axis centre-of-mass shift (m)")
    mass_scale: float | list[float] = Field(1.0, description="fixed mass factor, one or per link")
    inertia_scale: float | list[float] = Field(1.0, description="fixed rotational-inertia factor, one or per link")
    payload_mass: float = Field(0.0, ge=0, description="payload fused with the last link (kg)")
    payload_com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    payload_inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)
    viscous: float | list[float] = Field(0.0, description="plant-only viscous friction, one or per joint")
    coulomb: float | list[float] = Field(0.0, description="plant-only Coulomb friction, one or per joint")


class InitialConfig(_Strict):
    q0: list[float] = [0.5, 2.0]
    dq0: list[float] = [0.0, 0.0]


class MetricsConfig(_Strict):
    settle_threshold: float = Field(1e-3, gt=0)
    transient: float = Field(1.0, ge=0)


class Config(_Strict):
    name: str = "custom"
    description: str = ""
    seed: int = 0
    sim: SimConfig = SimConfig()
    plant: PlantConfig = PlantConfig()
    controller: ControllerConfig = ControllerConfig()
    reference: ReferenceConfig = ReferenceConfig()
    disturbance: DisturbanceConfig = DisturbanceConfig()
    uncertainty: UncertaintyConfig = UncertaintyConfig()
    initial: InitialConfig = InitialConfig()
    metrics: MetricsConfig = MetricsConfig()

    def to_dict(self) -> dict[str, Any]:
        return self.model_dump(mode="json")

    def to_toml(self) -> str:
        return tomli_w.dumps(_drop_none(self.to_dict()))

    def with_overrides(self, overrides: dict[str, Any]) -> "Config":
        data = self.to_dict()
        for key, value in overrides.items():
            _set_dotted(data, key, value)
        return config_from_dict(data)


def _drop_none(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _drop_none(v) for k, v in d.items() if v is not None}
    return d


def _allowed_keys(model: type[BaseModel], loc: tuple) -> list[str]:
    for part in loc[:-1]:
        field = model.model_fields.get(str(part))
        ann = field.annotation if field else None
        if not (isinstance(ann, type) and issubclass(ann, BaseModel)):
            return []
        model = ann
    return sorted(model.model_fields)


def _format_validation(err: ValidationError) -> str:
    lines = []
    for e in err.errors():
        key = ".".join(str(p) for p in e["loc"])
        if e["type"] == "extra_forbidden":
            allowed = ", ".join(_allowed_keys(Config, e["loc"]))
            lines.append(f"{key}: unknown key (allowed here: {allowed})")
        else:
            lines.append(f"{key} = {e.get('input')!r}: {e['msg']}")
    return "; ".join(lines)


def config_from_dict(data: dict[str, Any]) -> Config:
    """Validate a nested dict (as read from TOML) into a Config; raises ConfigError."""
    try:
        cfg = Config.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_format_validation(err)) from None
    check_gains(cfg)
    if cfg.plant.kind != "two_link" and not cfg.plant.model:
        raise ConfigError(f"plant.model is required for plant.kind = {cfg.plant.kind!r} "
                          f"(a {'URDF' if cfg.plant.kind == 'pinocchio' else 'MJCF'} path)")
    return cfg


def check_gains(cfg: Config) -> None:
    """Build the controller's gain objects so that range errors surface at load time."""
    from .runner import controller_parts

    try:
        controller_parts(cfg.controller)
    except GainError as e:
        key = e.name.split("(")[-1].rstrip(")") if "(" in e.name else e.name
        raise ConfigError(f"controller.{key} = {e.value!r} is out of range: must satisfy {e.allowed}") from None


def _set_dotted(data: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    node = data
    for p in parts[:-1]:
        if p not in node or not isinstance(node[p], dict):
            if p in node:
                raise ConfigError(f"{key}: {p} is not a table")
            node[p] = {}
        node = node[p]
    node[parts[-1]] = value


def parse_override(item: str) -> tuple[str, Any]:
    """``KEY=VALUE`` with VALUE parsed as a TOML value (bare words are taken as strings)."""
    if "=" not in item:
        raise ConfigError(f"--set {item!r}: expected KEY=VALUE, e.g. controller.beta=0.9")
    key, raw = item.split("=", 1)
    key, raw = key.strip(), raw.strip()
    if not key:
        raise ConfigError(f"--set {item!r}: empty key")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def builtin_names() -> list[str]:
    return sorted(p.name[:-5] for p in resources.files("fosmc.configs").iterdir() if p.name.endswith(".toml"))


def read_toml(source: str | Path) -> dict[str, Any]:
    """A TOML path, or the name of a built-in config."""
    path = Path(source)
    if path.is_file():
        text = path.read_text()
    elif str(source) in builtin_names():
        text = resources.files("fosmc.configs").joinpath(f"{source}.toml").read_text()
    else:
        raise ConfigError(f"config {str(source)!r} is neither a file nor a built-in config ({', '.join(builtin_names())})")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"config {str(source)!r} is not valid TOML: {e}") from None


MODEL_KEYS = ("model", "nominal_model")


def _resolve_model_paths(data: dict[str, Any], base: Path) -> None:
    """Model paths written in a config file are relative to that file; store them absolute so
    the saved copy of the config (config.toml of a run) still finds them."""
    plant = data.get("plant")
    if not isinstance(plant, dict):
        return
    for key in MODEL_KEYS:
        value = plant.get(key)
        if isinstance(value, str) and value and not Path(value).is_absolute():
            plant[key] = str((base / value).resolve())


def load_config(source: str | Path, overrides: dict[str, Any] | None = None) -> Config:
    """A validated Config from a TOML path or built-in name, with ``--set``-style overrides
    (model paths in overrides are relative to the working directory)."""
    data = read_toml(source)
    if Path(source).is_file():
        _resolve_model_paths(data, Path(source).resolve().parent)
    for key, value in (overrides or {}).items():
        _set_dotted(data, key, value)
    return config_from_dict(data)
