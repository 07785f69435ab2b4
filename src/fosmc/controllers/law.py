"""What every control law is: a [`Controller`][fosmc.controllers.law.Controller] subclass in one module, plus one
line in [`fosmc.controllers.registry`][fosmc.controllers.registry].

A law module defines

* its gains as frozen dataclasses whose ``__post_init__`` checks the ranges the law's proof
  needs (raising [`GainError`][fosmc.errors.GainError]; settings that are not gains raise
  [`OptionError`][fosmc.errors.OptionError]);
* ``from_config(keys)``: how the flat ``[controller]`` table maps onto those dataclasses
  ([`ControllerKeys`][fosmc.controllers.keys.ControllerKeys]), returning the keyword arguments of the
  constructor;
* the Controller subclass: ``kind`` (the config name), ``label``, ``source`` (where the law
  comes from, for the docs' table of laws), ``codes()``, ``parameters()`` and
  ``initial_state()`` (what its kernel needs, see [`fosmc.controllers.layout`][fosmc.controllers.layout]), what the
  tools read about it (``search_space`` and ``tuned_by_default`` for ``fosmc tune``,
  ``compare_entries`` for ``fosmc compare``), and ``kernel``: a plain function
  ``step(P, L, S, X)`` that fosmc compiles with numba on first use. The kernel reads its blocks
  with the views of [`fosmc.controllers.blocks`][fosmc.controllers.blocks] (reached as ``K.<name>``, a lazily
  imported module, so that the law module itself never imports numba), reads the measured
  state, the reference and the nominal model from ``X``, and writes tau, s, e2 and xi into it.

Everything else (engines, the real-time controller, configs) works for every law. A
controller is immutable: its working data lives in a [`ControllerState`][fosmc.controllers.law.ControllerState] that the
caller creates with ``init_state()`` and passes to every ``step``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Mapping

import numpy as np

from ..errors import OptionError, ShapeError
from .layout import IO, Layout


@dataclass(frozen=True)
class StepOutput:
    tau: np.ndarray
    s: np.ndarray
    e2: np.ndarray
    xi: np.ndarray


@dataclass(eq=False)
class ControllerState:
    """Working data of one run: the state vector S of the law's layout. ``view(name)`` returns
    one block (``state.view("xi")``); ``copy()`` snapshots the run."""

    S: np.ndarray
    layout: Layout

    def view(self, name: str) -> np.ndarray:
        return self.layout.state_view(self.S, name)

    def copy(self) -> "ControllerState":
        return ControllerState(self.S.copy(), self.layout)


class Controller:
    """Base of every control law (see the module docstring)."""

    kind: ClassVar[str] = ""
    label: ClassVar[str] = ""
    source: ClassVar[str] = ""  # where the law comes from (the docs' table of laws)
    kernel: ClassVar[Callable[..., None]]
    # fosmc tune: config key (under [controller]) -> (low, high, log scale), and the keys tuned
    # when none are named
    search_space: ClassVar[Mapping[str, tuple[float, float, bool]]] = {}
    tuned_by_default: ClassVar[tuple[str, ...]] = ()
    # fosmc compare: leaderboard label -> controller overrides besides controller.kind (and,
    # under "tuned", the gains the entry tunes when not tuned_by_default). Read from the class
    # itself only (own_attribute), so a subclass does not inherit its parent's entries.
    compare_entries: ClassVar[Mapping[str, Mapping[str, Any]]] = {}
    # the law reads X.C0, the nominal Coriolis matrix C0(q, dq) (a passivity-based law's C0 dq_r):
    # every engine fills it for such a law, from the model's Coriolis kernel or coriolis_matrix
    uses_coriolis: ClassVar[bool] = False

    def __init__(self, nominal, *, control_dt: float, horizon: float):
        if not (isinstance(control_dt, (int, float)) and control_dt > 0 and math.isfinite(control_dt)):
            raise OptionError("control_dt", control_dt, "a finite period > 0 (s)")
        if not (isinstance(horizon, (int, float)) and horizon > 0 and math.isfinite(horizon)):
            raise OptionError("horizon", horizon, "a finite duration > 0 (s)")
        self.nominal = nominal
        self.n = int(nominal.n)
        self.control_dt = float(control_dt)
        self.horizon = float(horizon)

    # --- what a law provides ----------------------------------------------------------------
    @classmethod
    def from_config(cls, keys) -> dict[str, Any]:
        """Constructor keyword arguments (besides nominal, control_dt, horizon) from the config table."""
        raise NotImplementedError

    def codes(self) -> Mapping:
        """Integer options, keyed by the members of one IntEnum (may be empty)."""
        return {}

    def parameters(self) -> Mapping:
        raise NotImplementedError

    def initial_state(self) -> Mapping:
        raise NotImplementedError

    def t1_bound(self) -> float | None:
        """Reaching-time bound, where the law has one (fixed-time reaching)."""
        return None

    def step_size_check(self, control_dt: float) -> str | None:
        """A message when the control period ``control_dt`` is in the region where the sampled
        loop rings or diverges."""
        return None

    # --- shared -----------------------------------------------------------------------------
    @functools.cached_property
    def layout(self) -> Layout:
        return Layout.build(self.n, self.codes(), self.parameters(), self.initial_state())

    @property
    def P(self) -> np.ndarray:
        return self.layout.P

    @property
    def L(self) -> np.ndarray:
        return self.layout.L

    def kernel_function(self) -> Callable:
        """The plain step function this instance runs (the class's ``kernel``; a law with
        several discretisations picks one here)."""
        return _kernel_of(type(self))

    @functools.cached_property
    def compiled(self):
        """The law's compiled kernel (numba dispatcher), shared by every instance running it."""
        from .._jit import compile_law

        return compile_law(self.kernel_function())

    @functools.cached_property
    def handle(self) -> int:
        """What compiled loops call the kernel through (see `fosmc._jit.law_handle`)."""
        from .._jit import handle

        return handle(self.compiled)

    def init_state(self) -> ControllerState:
        return ControllerState(self.layout.S0.copy(), self.layout)

    def step(self, state: ControllerState, q, dq, qd, dqd, ddqd) -> StepOutput:
        """One control step at the measured (q, dq) and the reference sample (qd, dqd, ddqd)."""
        n = self.n
        if state.layout is not self.layout:
            raise ShapeError("state was not created by this controller's init_state()")
        X = np.zeros(IO.size(n))
        x = IO.views(X, n)
        for name, a in (("q", q), ("dq", dq), ("qd", qd), ("dqd", dqd), ("ddqd", ddqd)):
            a = np.asarray(a, dtype=float)
            if a.shape != (n,):  # the compiled kernels do no bounds checks
                raise ShapeError(f"{name} must have shape ({n},) for a {n}-joint controller, got {a.shape}")
            x[name][:] = a
        self.nominal.mass_and_bias(x["q"], x["dq"], x["M0"], x["b0"])
        if self.uses_coriolis:
            x["C0"][:] = self.nominal.coriolis_matrix(x["q"], x["dq"])
        self.compiled(self.P, self.L, state.S, X)
        return StepOutput(x["tau"].copy(), x["s"].copy(), x["e2"].copy(), x["xi"].copy())


def own_attribute(cls: type, name: str, default: Any = None) -> Any:
    """``name`` as ``cls`` itself defines it (not inherited), else ``default``."""
    return cls.__dict__.get(name, default)


def _kernel_of(cls: type, name: str = "kernel") -> Callable:
    for base in cls.__mro__:
        if base.__dict__.get(name) is not None:
            k = base.__dict__[name]
            return k.__func__ if isinstance(k, staticmethod) else k
    raise TypeError(f"{cls.__name__} defines no {name}")
