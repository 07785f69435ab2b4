"""Compiled building blocks of the control-law kernels (imports numba).

Law modules reach these as ``K.<name>`` through a lazily imported module (`fosmc._lazy`),
so that reading a config never imports numba.

Views into the law's vectors (layout: [`fosmc.controllers.layout`][fosmc.controllers.layout]):

* ``code(L, i)``, ``param(P, L, i)``, ``state(S, L, i)`` (1-D), ``state2(S, L, i)`` (2-D);
* ``io(X, n)``: the step's inputs and outputs (the layout ``IO`` of
  [`fosmc.controllers.layout`][fosmc.controllers.layout]) as named views: ``x.q``, ``x.dq``, ``x.qd``, ``x.dqd``,
  ``x.ddqd``, ``x.M0`` (n x n), ``x.b0`` (= C0 dq + G0), then what the law writes: ``x.tau``,
  ``x.s``, ``x.e2`` (NaN for laws without it) and ``x.xi`` (the three robust-gain estimates used,
  zeros for laws without them);
* ``fractional_smc_blocks(P, L, S)``: the blocks of the fractional sliding-mode laws, named
  (``FractionalBlocks``).

Since N = -M0^-1 b0 - qdd_d, every law of the form tau = -M0 [N + w] is computed as
tau = b0 - M0 (w - qdd_d) (``apply_mass``): no matrix inverse is needed.

The fractional sliding-mode laws share a scratch matrix of ``WORK_ROWS`` rows (``_E1`` ...).
"""

from __future__ import annotations

import math
from collections import namedtuple

from .._jit import at, kernel, view1, view2
from ..fractional.kernels import frac_step
from ..signed_power import sig, sig_pair, switch  # noqa: F401  (re-exported for the law kernels)
from .fractional_smc import Codes, Params, State, StepSlot
from .layout import HEADER, IO_AT, IOViews

WORK_ROWS = 9
E1, DE1, E2, FI, FD, W, TMP, SHIFT, SHIFT2 = range(WORK_ROWS)


@kernel(inline=True)
def code(L, i):
    return L[HEADER + i]


@kernel(inline=True)
def _param_row(L, i):
    return HEADER + L[1] + 3 * i


@kernel(inline=True)
def _state_row(L, i):
    return HEADER + L[1] + 3 * L[2] + 3 * i


@kernel(inline=True)
def param(P, L, i):
    r = _param_row(L, i)
    return view1(P, L[r], L[r + 1] * L[r + 2])


@kernel(inline=True)
def state(S, L, i):
    r = _state_row(L, i)
    return view1(S, L[r], L[r + 1] * L[r + 2])


@kernel(inline=True)
def state2(S, L, i):
    r = _state_row(L, i)
    return view2(S, L[r], L[r + 1], L[r + 2])


@kernel(inline=True)
def io(X, n):
    """The slots of X as named views (IOViews)."""
    A = IO_AT
    return IOViews(view1(X, at(A.q, n), n), view1(X, at(A.dq, n), n), view1(X, at(A.qd, n), n),
                   view1(X, at(A.dqd, n), n), view1(X, at(A.ddqd, n), n), view2(X, at(A.M0, n), n, n),
                   view1(X, at(A.b0, n), n), view1(X, at(A.tau, n), n), view1(X, at(A.s, n), n),
                   view1(X, at(A.e2, n), n), view1(X, at(A.xi, n), 3))


@kernel(inline=True)
def coriolis_matrix(X, n):
    """X.C0, the nominal Coriolis matrix at the measured state, as an (n, n) view: filled by the
    loops for a law that declares ``uses_coriolis`` (not part of ``io``, whose eleven views
    registered laws unpack)."""
    return view2(X, at(IO_AT.C0, n), n, n)


@kernel(inline=True)
def surface_errors(q, dq, qd, dqd, mu1, mu2, mu11, mu22, e1, de1, e2, dterm):
    """e1 = q - q_d, e1', e2 = e1' + mu1 e1^[mu11] + mu2 e1^[mu22] (9) and dterm, the mu-terms
    of e2': mu1 mu11 |e1|^(mu11-1) e1' + mu2 mu22 |e1|^(mu22-1) e1' = (...)/|e1|, 0 at e1 = 0
    (the paper's rule)."""
    for i in range(q.shape[0]):
        e1[i] = q[i] - qd[i]
        de1[i] = dq[i] - dqd[i]
        p11, p22 = sig_pair(e1[i], mu11, mu22)
        e2[i] = de1[i] + mu1 * p11 + mu2 * p22
        dterm[i] = 0.0 if e1[i] == 0.0 else (mu1 * mu11 * p11 + mu2 * mu22 * p22) / e1[i] * de1[i]


@kernel(inline=True)
def robust_gain(xi, q, dq):
    """rho = xi1 + xi2 ||q|| + xi3 ||dq||^2, with ||q|| and ||dq||^2."""
    nq = 0.0
    ndq2 = 0.0
    for i in range(q.shape[0]):
        nq += q[i] * q[i]
        ndq2 += dq[i] * dq[i]
    nq = math.sqrt(nq)
    return xi[0] + xi[1] * nq + xi[2] * ndq2, nq, ndq2


@kernel(inline=True)
def adapt(adaptive, eta, h, xi, s, nq, ndq2):
    """Explicit Euler step of (27): xi_hat' = eta * (||s||, ||s|| ||q||, ||s|| ||dq||^2)."""
    if adaptive:
        ns = 0.0
        for i in range(s.shape[0]):
            ns += s[i] * s[i]
        ns = math.sqrt(ns)
        xi[0] += h * eta[0] * ns
        xi[1] += h * eta[1] * ns * nq
        xi[2] += h * eta[2] * ns * ndq2


@kernel(inline=True)
def fractional_pair(code, fp, fstate, fstate_c, caputo, x0, counter, work, x_row):
    """I and D of work[x_row] into work[FI], work[FD]; with caputo, D of x - x(0)."""
    n = work.shape[1]
    frac_step(code, fp, fstate, work[x_row], work[FI], work[FD])
    if caputo:
        if counter[0] == 0.0:
            for i in range(n):
                x0[i] = work[x_row, i]
        for i in range(n):
            work[SHIFT, i] = work[x_row, i] - x0[i]
        frac_step(code, fp, fstate_c, work[SHIFT], work[TMP], work[FD])


@kernel(inline=True)
def apply_mass(M0, b0, w, tau):
    """tau = b0 - M0 w."""
    n = b0.shape[0]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += M0[i, j] * w[j]
        tau[i] = b0[i] - acc


@kernel(inline=True)
def finish(M0, b0, w, tau, adaptive, eta, h, xi, xi_out, s_out, nq, ndq2, counter):
    """tau = b0 - M0 w; log the estimates used, then advance them and the step counter."""
    apply_mass(M0, b0, w, tau)
    for k in range(3):
        xi_out[k] = xi[k]
    adapt(adaptive, eta, h, xi, s_out, nq, ndq2)
    counter[0] += 1.0


# the blocks of the fractional sliding-mode laws' layout (fosmc.controllers.fractional_smc), named:
# gains, eta (adaptation rates), h (control period), boundary_layer, operator (the RL operator's
# parameters), adaptive, switching (code), caputo, method (operator code), frac and frac_caputo
# (operator histories), z, g_prev, xi, x0, counter, work
FractionalBlocks = namedtuple("FractionalBlocks", (
    "gains", "eta", "h", "boundary_layer", "operator", "adaptive", "switching", "caputo", "method", "frac",
    "frac_caputo", "z", "g_prev", "xi", "x0", "counter", "work"))


@kernel(inline=True)
def fractional_smc_blocks(P, L, S):
    """The law's vectors as FractionalBlocks (above)."""
    step = param(P, L, Params.STEP)
    return FractionalBlocks(
        param(P, L, Params.GAINS), param(P, L, Params.ETA), step[StepSlot.H], step[StepSlot.BOUNDARY_LAYER],
        param(P, L, Params.FRACTIONAL),
        code(L, Codes.ADAPTIVE) != 0, code(L, Codes.SWITCHING), code(L, Codes.CAPUTO) != 0, code(L, Codes.METHOD),
        state2(S, L, State.FRAC), state2(S, L, State.FRAC_CAPUTO), state2(S, L, State.Z),
        state2(S, L, State.G_PREV), state(S, L, State.XI), state(S, L, State.X0), state(S, L, State.COUNTER),
        state2(S, L, State.WORK))
