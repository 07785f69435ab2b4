"""Compiled one-step control laws. They take the nominal model already evaluated at the
measured state (M0 and b0 = C0 qd + G0), so the same kernel serves compiled and Python plants.

Since N = -M0^-1 b0 - qdd_d, every law of the form tau = -M0 [N + w] is computed as
tau = b0 - M0 (w - qdd_d): no matrix inverse is needed.

All laws share one signature (``control_step``) and write into caller-owned arrays; the
scratch matrix ``work`` (WORK_ROWS x n) removes every allocation from the step.
"""

from __future__ import annotations

import math

from .._jit import kernel

from ..fractional.kernels import frac_step
from ..signed_power import sig, sig_pair, switch

INTEGRAL_SURFACE, AFTFOSMC_LAW = 0, 1
WORK_ROWS = 9
_E1, _DE1, _E2, _FI, _FD, _W, _TMP, _SHIFT, _SHIFT2 = range(WORK_ROWS)


@kernel(inline=True)
def _robust_gain(xi, q, dq):
    nq = 0.0
    ndq2 = 0.0
    for i in range(q.shape[0]):
        nq += q[i] * q[i]
        ndq2 += dq[i] * dq[i]
    nq = math.sqrt(nq)
    return xi[0] + xi[1] * nq + xi[2] * ndq2, nq, ndq2


@kernel(inline=True)
def _adapt(adaptive, eta, h, xi, s, nq, ndq2):
    if adaptive:
        ns = 0.0
        for i in range(s.shape[0]):
            ns += s[i] * s[i]
        ns = math.sqrt(ns)
        xi[0] += h * eta[0] * ns
        xi[1] += h * eta[1] * ns * nq
        xi[2] += h * eta[2] * ns * ndq2


@kernel(inline=True)
def _fractional_pair(code, fp, fstate, fstate_c, caputo, x0, counter, work, x_row):
    """I and D of work[x_row] into work[_FI], work[_FD]; with caputo, D of x - x(0)."""
    n = work.shape[1]
    frac_step(code, fp, fstate, work[x_row], work[_FI], work[_FD])
    if caputo:
        if counter[0] == 0.0:
            for i in range(n):
                x0[i] = work[x_row, i]
        for i in range(n):
            work[_SHIFT, i] = work[x_row, i] - x0[i]
        frac_step(code, fp, fstate_c, work[_SHIFT], work[_TMP], work[_FD])


@kernel(inline=True)
def _apply_mass(M0, b0, w, tau):
    n = b0.shape[0]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += M0[i, j] * w[j]
        tau[i] = b0[i] - acc


@kernel(inline=True)
def _finish(M0, b0, w, tau, adaptive, eta, h, xi, xi_out, s_out, nq, ndq2, counter):
    """tau = b0 - M0 w; log the estimates used, then advance them and the step counter."""
    _apply_mass(M0, b0, w, tau)
    for k in range(3):
        xi_out[k] = xi[k]
    _adapt(adaptive, eta, h, xi, s_out, nq, ndq2)
    counter[0] += 1.0


@kernel(inline=True)
def integral_surface_step(
    g, eta, adaptive, sw_code, sw_width, h, caputo,
    code, fp, fstate, fstate_c, z, g_prev, xi, x0, counter, work,
    q, dq, qd, dqd, ddqd, M0, b0, tau, s_out, e2_out, xi_out,
):
    """FoIFxTSM (12)-(14) / AFoIFxTSM (25)-(27) with the surface (9), one control step.

    g = [sigma1, sigma2, sigma3, alpha1, alpha2, beta, mu1, mu2, mu11, mu22, sigma4, sigma5, gamma1, gamma2].
    The integrals of e2^[alpha] use the trapezoid rule; xi is advanced by explicit Euler after use.
    """
    n = q.shape[0]
    sigma1, sigma2, sigma3 = g[0], g[1], g[2]
    alpha1, alpha2 = g[3], g[4]
    mu1, mu2, mu11, mu22 = g[6], g[7], g[8], g[9]
    sigma4, sigma5, gamma1, gamma2 = g[10], g[11], g[12], g[13]
    e1, de1, e2 = work[_E1], work[_DE1], work[_E2]
    dterm = work[_SHIFT2]
    for i in range(n):
        e1[i] = q[i] - qd[i]
        de1[i] = dq[i] - dqd[i]
        p11, p22 = sig_pair(e1[i], mu11, mu22)
        e2[i] = de1[i] + mu1 * p11 + mu2 * p22
        # mu1 mu11 |e1|^(mu11-1) e1' + mu2 mu22 |e1|^(mu22-1) e1' = (...)/|e1|; 0 at e1 = 0 (paper's rule)
        dterm[i] = 0.0 if e1[i] == 0.0 else (mu1 * mu11 * p11 + mu2 * mu22 * p22) / e1[i] * de1[i]
    _fractional_pair(code, fp, fstate, fstate_c, caputo, x0, counter, work, _E2)
    frac_i, frac_d, w = work[_FI], work[_FD], work[_W]
    rho, nq, ndq2 = _robust_gain(xi, q, dq)
    for i in range(n):
        g1, g2 = sig_pair(e2[i], alpha1, alpha2)
        if counter[0] > 0.0:
            z[0, i] += 0.5 * h * (g_prev[0, i] + g1)
            z[1, i] += 0.5 * h * (g_prev[1, i] + g2)
        g_prev[0, i] = g1
        g_prev[1, i] = g2
        si = e2[i] + sigma1 * z[0, i] + sigma2 * z[1, i] + sigma3 * frac_i[i]
        s_out[i] = si
        e2_out[i] = e2[i]
        r1, r2 = sig_pair(si, gamma1, gamma2)
        w[i] = (
            sigma1 * g1 + sigma2 * g2 + sigma3 * frac_d[i] + dterm[i] - ddqd[i]
            + rho * switch(si, sw_code, sw_width) + sigma4 * r1 + sigma5 * r2
        )
    _finish(M0, b0, w, tau, adaptive, eta, h, xi, xi_out, s_out, nq, ndq2, counter)


@kernel(inline=True)
def aftfosmc_step(
    g, eta, adaptive, sw_code, sw_width, h, caputo,
    code, fp, fstate, fstate_c, z, g_prev, xi, x0, counter, work,
    q, dq, qd, dqd, ddqd, M0, b0, tau, s_out, e2_out, xi_out,
):
    """Baseline R-B: s = e1' + lam I^{1-alpha}[e1^[gamma]],
    tau = -M0 [N + lam D^alpha[e1^[gamma]] + rho_hat sign(s) + k2 s^[rho] + k1 s], adaptive law (27).

    g = [lam, gamma, alpha, k2, rho, k1]. e2 does not exist for this law and is logged as NaN;
    z and g_prev are unused (same signature as integral_surface_step).
    """
    n = q.shape[0]
    lam, gam, k2, rho_e, k1 = g[0], g[1], g[3], g[4], g[5]
    de1, y = work[_DE1], work[_E2]
    for i in range(n):
        de1[i] = dq[i] - dqd[i]
        y[i] = sig(q[i] - qd[i], gam)
    _fractional_pair(code, fp, fstate, fstate_c, caputo, x0, counter, work, _E2)
    frac_i, frac_d, w = work[_FI], work[_FD], work[_W]
    rho, nq, ndq2 = _robust_gain(xi, q, dq)
    for i in range(n):
        si = de1[i] + lam * frac_i[i]
        s_out[i] = si
        e2_out[i] = math.nan
        w[i] = lam * frac_d[i] - ddqd[i] + rho * switch(si, sw_code, sw_width) + k2 * sig(si, rho_e) + k1 * si
    _finish(M0, b0, w, tau, adaptive, eta, h, xi, xi_out, s_out, nq, ndq2, counter)


@kernel(inline=True)
def control_step(
    law, g, eta, adaptive, sw_code, sw_width, h, caputo,
    code, fp, fstate, fstate_c, z, g_prev, xi, x0, counter, work,
    q, dq, qd, dqd, ddqd, M0, b0, tau, s_out, e2_out, xi_out,
):
    """Dispatch on ``law`` (INTEGRAL_SURFACE or AFTFOSMC_LAW) with the shared signature."""
    if law == INTEGRAL_SURFACE:
        integral_surface_step(g, eta, adaptive, sw_code, sw_width, h, caputo, code, fp, fstate, fstate_c, z,
                              g_prev, xi, x0, counter, work, q, dq, qd, dqd, ddqd, M0, b0, tau, s_out, e2_out, xi_out)
    else:
        aftfosmc_step(g, eta, adaptive, sw_code, sw_width, h, caputo, code, fp, fstate, fstate_c, z,
                      g_prev, xi, x0, counter, work, q, dq, qd, dqd, ddqd, M0, b0, tau, s_out, e2_out, xi_out)
