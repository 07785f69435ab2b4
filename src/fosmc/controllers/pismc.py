"""The passivity-based integral sliding-mode law with a fractional-order integral in its surface
(Slotine and Li's reference-velocity design, J.-J. E. Slotine and W. Li, *Applied Nonlinear
Control*, 1991, sec. 9.2; the fractional integral as in the fractional SMC of robot arms):

    s = e' + L1 e + L2 I^lambda e,          e = q - q_d,
    q'_r = q'_d - L1 e - L2 I^lambda e,     (so s = q' - q'_r)
    q''_r = q''_d - L1 e' - L2 D^(1-lambda) e,
    tau = M0(q) q''_r + C0(q, q') q'_r + g0(q) + F0(q') - K_D s - rho sat(s / phi),

with the controller's model M0, C0 (Christoffel's, dM0/dt - 2 C0 skew-symmetric), g0 and its
friction F0; lambda = ``order`` in (0, 1], lambda = 1 the ordinary integral (integral SMC).
With an exact model, no disturbance and rho = 0, V = s^T M s / 2 has dV/dt = -s^T K_D s <= 0:
the passivity property the law is built on.

In discrete time (control period h, sample k, e = 0 before t = 0): D_k = D^(1-lambda) e at t_k
by the configured ``fractional_method`` (the current sample included; at lambda = 1, D_k = e_k),
and the integral is the running rectangle sum I_k = I_(k-1) + h D_k, never windowed itself (a
``gl-window`` method windows D only). Under the actuator's box the law clips its own torque and
does not advance the integral of a joint it clipped (conditional integration). The torque is
computed as M0 q''_r + C0 (q'_r - q') + b0, b0 = C0 q' + g0 + F0 the nominal bias the loop gives
every law; C0 is filled for this law by every engine (``uses_coriolis``).

Config keys (``[controller]``, ``kind = "pismc"``): ``lambda1`` (1/s), ``lambda2``, ``kd``
(N m s/rad), ``switching_gain`` (rho, N m: the key ``rho`` is AFTFOSMC's exponent), ``phi``
(rad/s; the boundary layer of sat), each one value or one per joint; ``order`` (lambda); ``fractional_method``, ``fractional_memory``, ``soe_tolerance`` for
the operator of order 1 - lambda. Logged: s; e2 NaN and xi 0 (the law has neither).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from .._lazy import lazy_module
from ..errors import ConfigError, GainError, OptionError
from .gains import check_range
from .implicit import actuator_limits
from .law import Controller

K = lazy_module("fosmc.controllers.blocks")
C = lazy_module("fosmc.controllers.classic_blocks")

PER_JOINT = ("lambda1", "lambda2", "kd", "switching_gain", "phi")
LAMBDA1, LAMBDA2, KD, RHO, PHI = range(len(PER_JOINT))  # rows of the gains block (n each)


def _one_or_many(name: str, value, low: float, low_closed: bool) -> float | tuple[float, ...]:
    values = list(value) if isinstance(value, (list, tuple)) else [value]
    if not values:
        raise GainError(name, value, "one value or one per joint")
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise GainError(name, value, "a number, or a list of numbers (one per joint)")
        check_range(name, v, low, low_closed=low_closed)
    return float(values[0]) if len(values) == 1 else tuple(float(v) for v in values)


@dataclass(frozen=True)
class PISMCGains:
    """L1, L2 > 0 of the surface, K_D > 0, rho >= 0 (``switching_gain``), phi > 0 (one value or per
    joint), and the
    integral's order lambda in (0, 1]. With the defaults (a double pole at 10 rad/s in the
    surface), the paper's arm stays within 1e-4 rad of its reference over the second half of its
    run, under its model error and disturbance."""

    lambda1: float | tuple[float, ...] = 20.0
    lambda2: float | tuple[float, ...] = 100.0
    kd: float | tuple[float, ...] = 200.0
    switching_gain: float | tuple[float, ...] = 10.0
    phi: float | tuple[float, ...] = 0.05
    order: float = 1.0

    def __post_init__(self) -> None:
        for name, low, closed in (("lambda1", 0.0, False), ("lambda2", 0.0, False), ("kd", 0.0, False),
                                  ("switching_gain", 0.0, True), ("phi", 0.0, False)):
            object.__setattr__(self, name, _one_or_many(name, getattr(self, name), low, closed))
        if isinstance(self.order, bool) or not isinstance(self.order, (int, float)) or not 0.0 < self.order <= 1.0:
            raise GainError("order", self.order, "0 < order <= 1")
        object.__setattr__(self, "order", float(self.order))

    def rows(self, n: int) -> np.ndarray:
        """The per-joint gains as a (5, n) block (rows LAMBDA1 .. PHI)."""
        out = np.empty((len(PER_JOINT), n))
        for r, name in enumerate(PER_JOINT):
            value = np.atleast_1d(np.asarray(getattr(self, name), dtype=float))
            if value.size not in (1, n):  # the model's joint count is known only here
                raise ConfigError(f"controller.{name} = {value.tolist()!r}: needs one value or {n} (one per joint of "
                                  f"the model)")
            out[r] = value if value.size == n else value[0]
        return out


@dataclass(frozen=True)
class PISMCOptions:
    """The operator of order 1 - lambda (lambda < 1): its method, gl-window's window, the
    sum-of-exponentials tolerance (the fractional laws' keys of the same names)."""

    fractional_method: str = "soe"
    fractional_memory: float | None = None
    soe_tolerance: float = 1e-8

    def __post_init__(self) -> None:
        from ..fractional.methods import METHODS
        from ..fractional.methods import check_window

        if self.fractional_method not in METHODS:
            raise OptionError("fractional_method", self.fractional_method, f"one of {sorted(METHODS)}")
        if not 0 < self.soe_tolerance < 1e-2:
            raise OptionError("soe_tolerance", self.soe_tolerance, "0 < soe_tolerance < 0.01")
        check_window(self.fractional_method, self.fractional_memory)


class Codes(enum.IntEnum):
    FRACTIONAL = 0  # 1: D = D^(1-lambda) e by the operator; 0: lambda = 1, D = e
    METHOD = 1  # the operator's method code


class Params(enum.IntEnum):
    GAINS = 0  # (5, n): lambda1, lambda2, kd, switching_gain (rho), phi per joint
    STEP = 1  # [h]
    LIMITS = 2  # (n,) the torque box (inf: none)
    FRACTIONAL = 3  # the operator's parameter vector (empty at lambda = 1)


class State(enum.IntEnum):
    INTEGRAL = 0  # (n,) I_k
    BEFORE = 1  # (n,) I_(k-1), restored on a clipped joint
    SATURATED = 2  # (n,) 1 where the last torque was clipped
    FRAC = 3  # (n, size) the operator's history of e ((0, size) at lambda = 1)
    WORK = 4  # (5, n): e, D, q'_r, q''_r, scratch


def pismc_step(P, L, S, X):
    """One step of the law (module docstring)."""
    n = L[0]
    io = K.io(X, n)
    q, dq, qd, dqd, ddqd, M0, b0 = io.q, io.dq, io.qd, io.dqd, io.ddqd, io.M0, io.b0
    C0 = K.coriolis_matrix(X, n)
    tau, s_out, e2_out, xi_out = io.tau, io.s, io.e2, io.xi
    g = K.param(P, L, Params.GAINS)
    h = K.param(P, L, Params.STEP)[0]
    limits = K.param(P, L, Params.LIMITS)
    integral, before = K.state(S, L, State.INTEGRAL), K.state(S, L, State.BEFORE)
    saturated = K.state(S, L, State.SATURATED)
    work = K.state2(S, L, State.WORK)
    e, d, dqr, ar, tmp = work[0], work[1], work[2], work[3], work[4]
    for i in range(n):
        e[i] = q[i] - qd[i]
    if K.code(L, Codes.FRACTIONAL) != 0:
        K.frac_step(K.code(L, Codes.METHOD), K.param(P, L, Params.FRACTIONAL), K.state2(S, L, State.FRAC), e, tmp, d)
    else:
        for i in range(n):
            d[i] = e[i]
    for i in range(n):
        l1, l2 = g[LAMBDA1 * n + i], g[LAMBDA2 * n + i]
        before[i] = integral[i]
        integral[i] += h * d[i]
        de = dq[i] - dqd[i]
        s_out[i] = de + l1 * e[i] + l2 * integral[i]
        dqr[i] = dqd[i] - l1 * e[i] - l2 * integral[i]
        ar[i] = ddqd[i] - l1 * de - l2 * d[i]
    for i in range(n):
        t = b0[i]
        for j in range(n):
            t += M0[i, j] * ar[j] + C0[i, j] * (dqr[j] - dq[j])
        s = s_out[i]
        phi = g[PHI * n + i]
        t -= g[KD * n + i] * s + g[RHO * n + i] * min(max(s / phi, -1.0), 1.0)
        tau[i] = t
        e2_out[i] = math.nan
    for j in range(3):
        xi_out[j] = 0.0
    C.clip_to_box(tau, limits, saturated)
    for i in range(n):
        if saturated[i] != 0.0:
            integral[i] = before[i]  # conditional integration: the box, not the integral, limits this joint


class PISMC(Controller):
    kind = "pismc"
    label = "passivity-based fractional integral SMC"
    source = "Slotine & Li, *Applied Nonlinear Control*, 1991, §9.2, with a fractional-order integral in s"
    search_space = {"lambda1": (1.0, 100.0, True), "lambda2": (1.0, 1000.0, True), "kd": (1.0, 1000.0, True),
                    "switching_gain": (0.0, 50.0, False), "phi": (1e-3, 1.0, True), "order": (0.3, 1.0, False)}
    tuned_by_default = ("lambda1", "lambda2", "kd")
    compare_entries = {"passivity-based SMC": {}, "passivity-based fractional SMC": {"controller.order": 0.7}}
    uses_coriolis = True
    reads_actuator = True  # it clips to the box itself, for its anti-windup
    adaptive = False
    kernel = staticmethod(pismc_step)

    def __init__(self, nominal, gains: PISMCGains | None = None, options: PISMCOptions | None = None, *,
                 control_dt: float, horizon: float, torque_limit=None, rate_limit: float | None = None):
        super().__init__(nominal, control_dt=control_dt, horizon=horizon)
        self.gains = gains or PISMCGains()
        self.options = options or PISMCOptions()
        self._rows = self.gains.rows(self.n)
        self.torque_limit, self.rate_limit = actuator_limits(torque_limit, rate_limit, self.n)
        self.operator = None
        if self.gains.order < 1.0:
            from ..fractional.operator import design

            o = self.options
            self.operator = design(1.0 - self.gains.order, self.control_dt, self.horizon + 2 * self.control_dt,
                                   method=o.fractional_method, tolerance=o.soe_tolerance, memory=o.fractional_memory)

    @classmethod
    def from_config(cls, keys):
        return {"gains": keys.build(PISMCGains), "options": keys.build(PISMCOptions)}

    def codes(self):
        return {Codes.FRACTIONAL: int(self.operator is not None),
                Codes.METHOD: 0 if self.operator is None else self.operator.code}

    def parameters(self):
        return {Params.GAINS: self._rows, Params.STEP: np.array([self.control_dt]), Params.LIMITS: self.torque_limit,
                Params.FRACTIONAL: np.zeros(0) if self.operator is None else self.operator.params}

    def initial_state(self):
        n = self.n
        frac = np.zeros((0, 1)) if self.operator is None else self.operator.init_state(n)
        return {State.INTEGRAL: np.zeros(n), State.BEFORE: np.zeros(n), State.SATURATED: np.zeros(n),
                State.FRAC: frac, State.WORK: np.zeros((5, n))}
