"""What one run is made of: the objects (:class:`Scenario`) and the run's settings (:class:`RunSpec`).

``fosmc.build.build_scenario(config)`` makes both from a config; code that assembles its own
plant or controller makes them directly and passes the scenario to
:func:`fosmc.simulate.simulate`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from .errors import OptionError

HOLDS = ("auto", "stage", "step")


@dataclass(frozen=True)
class RunSpec:
    """The settings of one run.

    dt: integration and control step (s); t_final: horizon (s); q0, dq0: initial state.
    max_abs_state, max_abs_torque: a run whose |q|, |dq| or |tau| exceed these (or turn
    non-finite) stops with :class:`~fosmc.errors.DivergenceError`.
    noise_q, noise_dq: standard deviations of the white noise on the measured q and dq, drawn
    from ``noise_seed`` (the controller reads the noisy state; the logs keep the true one).
    disturbance_hold: ``stage`` (tau_d at the RK4 stage times), ``step`` (tau_d(t_k) held over
    the step, what a MuJoCo plant does) or ``auto`` (the plant's first supported hold).
    log_every: keep every log_every-th sample (and the last) in the result; the metrics still
    see every sample (:attr:`fosmc.result.Result.full`).
    """

    dt: float
    t_final: float
    q0: tuple[float, ...]
    dq0: tuple[float, ...]
    max_abs_state: float = 1e4
    max_abs_torque: float = 1e9
    noise_q: float = 0.0
    noise_dq: float = 0.0
    noise_seed: int = 0
    disturbance_hold: str = "auto"
    log_every: int = 1

    def __post_init__(self) -> None:
        for name, v in (("sim.dt", self.dt), ("sim.t_final", self.t_final), ("sim.max_abs_state", self.max_abs_state),
                        ("sim.max_abs_torque", self.max_abs_torque)):
            if not (isinstance(v, (int, float)) and v > 0 and (math.isfinite(v) or name.startswith("sim.max"))):
                raise OptionError(name, v, "> 0")
        for name, v in (("sim.noise_q", self.noise_q), ("sim.noise_dq", self.noise_dq)):
            if not (isinstance(v, (int, float)) and v >= 0 and math.isfinite(v)):
                raise OptionError(name, v, ">= 0 (a standard deviation)")
        if not (isinstance(self.log_every, int) and not isinstance(self.log_every, bool) and self.log_every >= 1):
            raise OptionError("sim.log_every", self.log_every, "an integer >= 1")
        if not (isinstance(self.noise_seed, int) and not isinstance(self.noise_seed, bool) and self.noise_seed >= 0):
            raise OptionError("sim.noise_seed", self.noise_seed, "an integer >= 0")
        if self.disturbance_hold not in HOLDS:
            raise OptionError("disturbance.hold", self.disturbance_hold, f"one of {HOLDS}")
        object.__setattr__(self, "q0", tuple(float(v) for v in self.q0))
        object.__setattr__(self, "dq0", tuple(float(v) for v in self.dq0))

    @property
    def steps(self) -> int:
        """N: the run has samples t_k = k dt for k = 0 .. N."""
        return int(round(self.t_final / self.dt))

    @property
    def noisy(self) -> bool:
        return self.noise_q > 0 or self.noise_dq > 0


@dataclass(frozen=True)
class Scenario:
    """Everything one run needs: plant (the true dynamics), controller (built on its nominal
    model), reference, disturbance and the run's settings; ``config`` is the config it was
    built from, if any (recorded in the result)."""

    plant: Any
    controller: Any
    reference: Any
    disturbance: Any
    run: RunSpec
    config: Any = field(default=None, repr=False)

    @property
    def true_model(self) -> Any:
        return self.plant.model
