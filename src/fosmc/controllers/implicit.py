"""The semi-implicit discretisation of the integral-surface laws (``controller.discretization =
"implicit"``): what survives a real sampled loop (a 1 kHz period, a torque box, a plant
lighter than its model, large initial errors). The paper gives only the continuous law; the
explicit discretisation (the default) is fosmc's reading of it and the one Table 3 is made with.

At sample k (period h; measured q_k, dq_k; nominal M0, b0 at that state) the law chooses the
commanded acceleration a_k = M0^-1 (tau_k - b0) so that the nominal one-step prediction of the
surface lands on the backward-Euler reaching law

    s_{k+1} = s_k - h [sigma4 s_{k+1}^[gamma1] + sigma5 s_{k+1}^[gamma2] + K_k zeta],
    zeta in Sgn(s_{k+1}),  K_k = xi1 + xi2 ||q_k|| + xi3 ||dq_k||^2,

the implicit sliding-mode discretisation of Acary & Brogliato (Syst. Control Lett. 59(5),
2010): when |s_k| <= h K_k the solution is s_{k+1} = 0 with zeta = s_k / (h K_k) (the
projection onto [-1, 1]), so the switching term is continuous in the state and the loop does
not chatter; otherwise zeta = sign(s_k) and |s_{k+1}| solves a scalar monotone equation
(Newton, [`fosmc.controllers.implicit_blocks.reaching`][fosmc.controllers.implicit_blocks.reaching]).

The prediction: e2_{k+1} = e2_k + Delta with Delta = h (a_k - qdd_r + P_k) (P_k the mu-terms of
e2'), the integrals of e2^[alpha] advanced explicitly (z_{k+1} = z_k + h e2_k^[alpha]), and the
fractional integral split exactly into the part the next sample changes and the history,
I_{k+1} = I^ + c_I Delta, with I^ the next integral if e2 stayed at e2_k (read from the
operator's advanced history) and c_I the operator's weight of its newest sample
([`FractionalOperator.integral_weight`][fosmc.fractional.operator.FractionalOperator.integral_weight];
h^(1-beta)/Gamma(3-beta) for ``soe``). Solving s_{k+1} - s_k = -h R* for Delta:

    Delta = -[h R* + h (sigma1 e2^[alpha1] + sigma2 e2^[alpha2]) + sigma3 (I^ - I_k)] / (1 + sigma3 c_I),
    R* = (s_k - s_{k+1}) / h,   a_k = Delta / h + qdd_r - P_k,   tau_u = b0 + M0 a_k.

The explicit law feeds sigma3 D^beta e2 back, whose newest increment (weight ~0.92 at the
paper's gains) carries the torque of the previous sample: with a model heavier than the
plant, or h = 1 ms, that loop is unstable. Here the newest sample is solved for, and only the
history (weights ~1e-2) is fed back; the design is worked out in docs/real-arm.md.

Around it, each a key of ``[controller]`` (read only when ``discretization = "implicit"``):

* torque box (``[actuator] torque_limit``, ``rate_limit``): tau is the projection of tau_u onto
  the box, in the acceleration metric ||M0^-1 (tau - tau_u)|| by default (``box_projection =
  "acceleration"``; ``"clip"`` per joint): with a strongly coupled M0 per-joint clipping can turn
  one joint's demand into the wrong sign on the other;
* anti-windup (``anti_windup = true``): the integrals of e2^[alpha] of a joint on a bound are
  not advanced, and the estimates xi are frozen while the box acts (conditional integration);
* adaptation without drift: outside the dead zone, i.e. while some |s_k,i| > h K_k (the gain
  cannot yet hold s at 0) and ||s_k|| > adapt_dead_zone, xi_{k+1} = clip((xi_k + h eta phi_k
  ||s_k||) / (1 + h adapt_leakage), 0, xi_max), phi = (1, ||q||, ||dq||^2); inside it xi is
  frozen: dead zone, leakage (sigma-modification) with its own rate, projection (Ioannou &
  Sun, Robust Adaptive Control, 1996);
* start-up (``startup = "ramp"``): sigma3 rises linearly over ``startup_time`` instead of
  firing the zero-history kick at t = 0;
* a reference governor for errors the box cannot remove quickly (``governor_acceleration`` >
  0): the law tracks q_r = q_d + e_g, where the offset e_g starts at the measured error and is
  steered to 0 with |e_g''| <= governor_acceleration and |e_g'| <= governor_velocity
  ([`fosmc.controllers.implicit_blocks.governed_reference`][fosmc.controllers.implicit_blocks.governed_reference]).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import OptionError
from ..slots import Slot, VectorLayout, fixed
from .gains import check_range

DISCRETIZATIONS = ("explicit", "implicit")
STARTUPS = ("kick", "ramp")
PROJECTIONS = ("acceleration", "clip")  # codes of implicit_blocks.ACCELERATION, CLIP
# the governor's authority as fosmc tune searches it (the governed laws' search spaces): from one
# that holds the reference back to one with no effect inside the box
GOVERNOR_RANGE = (0.1, 1000.0, True)
MATRICES = 15  # rows of State.IWORK before its three n x n matrices (implicit_blocks)

# the Params.IMPLICIT block (Discretization.packed); implicit_blocks reads it by these names
IMPLICIT_PARAMS = VectorLayout("implicit", (
    Slot("c_i", fixed(1), "the operator's weight of its newest sample"),
    Slot("leakage", fixed(1), "adapt_leakage"),
    Slot("dead_zone", fixed(1), "adapt_dead_zone"),
    Slot("xi_max", fixed(3), "xi_max"),
    Slot("ramp", fixed(1), "startup_time with startup = 'ramp', else 0"),
    Slot("governor_acceleration", fixed(1), "governor_acceleration"),
    Slot("governor_velocity", fixed(1), "governor_velocity"),
    Slot("projection", fixed(1), "box_projection (index in PROJECTIONS)"),
    Slot("anti_windup", fixed(1), "1 with anti_windup"),
    Slot("rate_limit", fixed(1), "actuator.rate_limit (N m/s, inf: none)"),
))


@dataclass(frozen=True)
class Discretization:
    """How the law is sampled (see the module docstring); every field but ``discretization``
    is read only by the implicit one."""

    discretization: str = "explicit"
    adapt_leakage: float = 0.0
    adapt_dead_zone: float = 0.0
    xi_max: tuple[float, float, float] = (1e3, 1e3, 1e3)
    startup: str = "kick"
    startup_time: float = 5e-3
    box_projection: str = "acceleration"
    anti_windup: bool = True
    governor_acceleration: float = 0.0
    governor_velocity: float = 1.0

    def __post_init__(self) -> None:
        for name, allowed in (("discretization", DISCRETIZATIONS), ("startup", STARTUPS),
                              ("box_projection", PROJECTIONS)):
            if getattr(self, name) not in allowed:
                raise OptionError(name, getattr(self, name), f"one of {list(allowed)}")
        for name in ("adapt_leakage", "adapt_dead_zone", "governor_acceleration"):
            check_range(name, getattr(self, name), 0.0, low_closed=True)
        for name in ("startup_time", "governor_velocity"):
            check_range(name, getattr(self, name), 0.0)
        for i, v in enumerate(self.xi_max):
            check_range(f"xi_max[{i}]", v, 0.0)

    @property
    def implicit(self) -> bool:
        return self.discretization == "implicit"

    def packed(self, integral_weight: float, rate_limit: float) -> np.ndarray:
        """The Params.IMPLICIT vector (layout IMPLICIT_PARAMS)."""
        ramp = self.startup_time if self.startup == "ramp" else 0.0
        return IMPLICIT_PARAMS.pack(0, {
            "c_i": integral_weight, "leakage": self.adapt_leakage, "dead_zone": self.adapt_dead_zone,
            "xi_max": self.xi_max, "ramp": ramp, "governor_acceleration": self.governor_acceleration,
            "governor_velocity": self.governor_velocity, "projection": PROJECTIONS.index(self.box_projection),
            "anti_windup": float(self.anti_windup), "rate_limit": rate_limit})


def check_implicit(options, d: Discretization) -> None:
    """The implicit law solves the set-valued sign exactly and uses the RL integral of e2."""
    if not d.implicit:
        return
    if options.switching != "sign":
        raise OptionError("controller.switching", options.switching,
                          "'sign' with discretization = 'implicit' (it solves the set-valued sign exactly; "
                          "a boundary layer is not needed)")
    if options.caputo:
        raise OptionError("controller.caputo", options.caputo,
                          "false with discretization = 'implicit' (use startup = 'ramp' to avoid the t = 0 kick)")


def actuator_limits(torque_limit, rate_limit, n: int) -> tuple[np.ndarray, float]:
    """(per-joint torque limits, inf where none; rate limit, inf when none)."""
    from ..scenario import torque_box

    rate = math.inf if rate_limit is None else float(rate_limit)
    return torque_box(torque_limit, n), rate
