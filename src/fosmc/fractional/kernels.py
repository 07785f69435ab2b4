"""Compiled streaming kernels for the RL pair (I^{1-b} f, D^b f) over several channels.

Every method packs its fixed data into one float64 vector ``p`` and keeps its working data
in a float64 matrix ``state`` of shape ``(channels, state_size)``; ``frac_step`` dispatches on
an integer method code, so a compiled controller can call any method. The layouts are
documented next to each kernel; ``operator.py`` builds ``p``.

Step-0 convention (every method but ``oustaloup``): ``D_0 = h^{-b} f_0``. ``I_0`` is 0 for the
product-integration family (``soe``, ``pi-direct``: the integral over an empty interval) and
``h^{1-b} f_0`` for the Grunwald-Letnikov family (``gl``, ``gl-direct``, ``gl-window``).
"""

from __future__ import annotations

from .._jit import kernel
from ..errors import ShapeError
from .methods import GL, GL_DIRECT, GL_WINDOW, PI_DIRECT, SOE

# soe: p = [b, h, K, cI0, cI1, cD0, ck, d0, w(K), E(K), A(K), B(K)]
#      state[c] = [n, f_prev, f0, HI(K), HD(K)]
SOE_HEADER = 8
SOE_STATE_HEADER = 3


@kernel(fast=True)
def _soe_step(p, state, x, out_i, out_d):
    b, h, K = p[0], p[1], int(p[2])
    c_i0, c_i1, c_d0, c_k, d0 = p[3], p[4], p[5], p[6], p[7]
    w0 = SOE_HEADER
    e0, a0, b0 = w0 + K, w0 + 2 * K, w0 + 3 * K
    n = state[0, 0]
    if n == 0.0:
        for c in range(x.shape[0]):
            out_i[c] = 0.0
            out_d[c] = d0 * x[c]
            state[c, 0] = 1.0
            state[c, 1] = x[c]
            state[c, 2] = x[c]
        return
    # exact RL start term f0 * t_n^{-b} / Gamma(1-b), shared by all channels
    k_t = c_k * (n * h) ** (-b)
    hi0 = SOE_STATE_HEADER
    hd0 = SOE_STATE_HEADER + K
    for c in range(x.shape[0]):
        f = x[c]
        fp = state[c, 1]
        df = f - fp
        slope = df / h
        acc_i = 0.0
        acc_d = 0.0
        # one pass over the modes: read the history at t_n, then advance it to t_{n+1}
        for j in range(K):
            vi = state[c, hi0 + j]
            vd = state[c, hd0 + j]
            wj = p[w0 + j]
            ej = p[e0 + j]
            aj = p[a0 + j]
            acc_i += wj * vi
            acc_d += wj * vd
            state[c, hi0 + j] = ej * vi + aj * fp + p[b0 + j] * df
            state[c, hd0 + j] = ej * vd + aj * slope
        out_i[c] = c_i0 * f - c_i1 * df + acc_i
        out_d[c] = state[c, 2] * k_t + c_d0 * df + acc_d
        state[c, 0] = n + 1.0
        state[c, 1] = f


# gl: p = [b, h, K, h^(1-b), sum(c), c(K), r(K)];  state[c] = [I_prev, T(K)]
GL_HEADER = 5


@kernel(fast=True)
def _gl_step(p, state, x, out_i, out_d):
    h, K, h_a, c_sum = p[1], int(p[2]), p[3], p[4]
    c0, r0 = GL_HEADER, GL_HEADER + K
    for c in range(x.shape[0]):
        f = x[c]
        acc = 0.0
        for j in range(K):
            t = p[r0 + j] * state[c, 1 + j] + f
            state[c, 1 + j] = t
            acc += p[c0 + j] * t
        val = h_a * (f + acc - c_sum * f)
        out_i[c] = val
        out_d[c] = (val - state[c, 0]) / h
        state[c, 0] = val


# gl-direct: p = [b, h, N, h^(1-b), h^(-b), wI(N), wD(N)];  state[c] = [n, f_0 .. f_{N-1}]
# pi-direct: p = [b, h, N, cpre, ck, d0, A(N), a0(N), bL(N)];  state[c] = [n, f_0 .. f_{N-1}]
DIRECT_HEADER = 6


@kernel
def _gl_direct_step(p, state, x, out_i, out_d):
    N, h_a, h_b = int(p[2]), p[3], p[4]
    n = int(state[0, 0])
    if n >= N:
        raise ShapeError("full-memory fractional operator: run is longer than its design horizon")
    wi, wd = DIRECT_HEADER, DIRECT_HEADER + N
    for c in range(x.shape[0]):
        state[c, 1 + n] = x[c]
        acc_i = 0.0
        acc_d = 0.0
        for k in range(n + 1):
            f = state[c, 1 + n - k]
            acc_i += p[wi + k] * f
            acc_d += p[wd + k] * f
        out_i[c] = h_a * acc_i
        out_d[c] = h_b * acc_d
        state[c, 0] = n + 1.0


# gl-window: p = [b, h, N, h^(1-b), h^(-b), 0, wI(N), wD(N)] (gl-direct's, N the window);
#            state[c] = [n, the last N samples, sample m at 1 + m % N]
@kernel
def _gl_window_step(p, state, x, out_i, out_d):
    """gl-direct over the last N samples only (the short-memory principle): the same weights,
    summed newest first in the same order, so a window longer than the run gives gl-direct's
    numbers bit for bit."""
    N, h_a, h_b = int(p[2]), p[3], p[4]
    n = int(state[0, 0])
    now = n % N
    count = min(n + 1, N)
    wi, wd = DIRECT_HEADER, DIRECT_HEADER + N
    for c in range(x.shape[0]):
        state[c, 1 + now] = x[c]
        acc_i = 0.0
        acc_d = 0.0
        for k in range(count):
            j = now - k
            if j < 0:
                j += N
            f = state[c, 1 + j]
            acc_i += p[wi + k] * f
            acc_d += p[wd + k] * f
        out_i[c] = h_a * acc_i
        out_d[c] = h_b * acc_d
        state[c, 0] = n + 1.0


@kernel
def _pi_direct_step(p, state, x, out_i, out_d):
    b, h, N, c_pre, c_k, d0 = p[0], p[1], int(p[2]), p[3], p[4], p[5]
    n = int(state[0, 0])
    if n >= N:
        raise ShapeError("full-memory fractional operator: run is longer than its design horizon")
    pa, p0, pb = DIRECT_HEADER, DIRECT_HEADER + N, DIRECT_HEADER + 2 * N
    for c in range(x.shape[0]):
        state[c, 1 + n] = x[c]
        if n == 0:
            out_i[c] = 0.0
            out_d[c] = d0 * x[c]
        else:
            f0 = state[c, 1]
            acc_i = p[p0 + n] * f0
            acc_d = f0 * c_k * (n * h) ** (-b)
            for j in range(1, n + 1):
                acc_i += p[pa + n - j] * state[c, 1 + j]
                acc_d += (state[c, 1 + j] - state[c, j]) * p[pb + n - j]
            out_i[c] = c_pre * acc_i
            out_d[c] = acc_d
        state[c, 0] = n + 1.0


# oustaloup: p = [b, h, S, gI, gD, (a, b0, b1) x S for I, (a, b0, b1) x S for D]
#            state[c] = [xprev_I(S), yprev_I(S), xprev_D(S), yprev_D(S)]
OUS_HEADER = 5


@kernel(inline=True)
def _cascade(p, off, S, state, c, soff, u):
    for k in range(S):
        a, g0, g1 = p[off + 3 * k], p[off + 3 * k + 1], p[off + 3 * k + 2]
        y = a * state[c, soff + S + k] + g0 * u + g1 * state[c, soff + k]
        state[c, soff + k] = u
        state[c, soff + S + k] = y
        u = y
    return u


@kernel
def _oustaloup_step(p, state, x, out_i, out_d):
    S, g_i, g_d = int(p[2]), p[3], p[4]
    for c in range(x.shape[0]):
        out_i[c] = g_i * _cascade(p, OUS_HEADER, S, state, c, 0, x[c])
        out_d[c] = g_d * _cascade(p, OUS_HEADER + 3 * S, S, state, c, 2 * S, x[c])


@kernel(inline=True)
def frac_step(code, p, state, x, out_i, out_d):
    """Advance one sample: out_i <- I^{1-b} x, out_d <- D^b x for every channel."""
    if code == SOE:
        _soe_step(p, state, x, out_i, out_d)
    elif code == GL:
        _gl_step(p, state, x, out_i, out_d)
    elif code == GL_DIRECT:
        _gl_direct_step(p, state, x, out_i, out_d)
    elif code == PI_DIRECT:
        _pi_direct_step(p, state, x, out_i, out_d)
    elif code == GL_WINDOW:
        _gl_window_step(p, state, x, out_i, out_d)
    else:
        _oustaloup_step(p, state, x, out_i, out_d)


@kernel(fast=True)
def _soe_next_integral(p, state, x, out):
    """out <- I at the next sample if that sample repeated x (the current one): c_i0 x plus the
    history just advanced by _soe_step. Only the history is read, so this is the exact
    history part of I_{n+1} (I_{n+1} = out + (c_i0 - c_i1) (f_{n+1} - x))."""
    K = int(p[2])
    w0 = SOE_HEADER
    hi0 = SOE_STATE_HEADER
    for c in range(x.shape[0]):
        acc = 0.0
        for j in range(K):
            acc += p[w0 + j] * state[c, hi0 + j]
        out[c] = p[3] * x[c] + acc


@kernel(inline=True)
def next_integral(code, p, state, scratch, x, out, tmp):
    """out <- I^{1-b} at the next sample with that sample equal to x (the one just consumed),
    without advancing ``state``: for ``soe`` from its history directly, for the other methods
    by stepping a copy in ``scratch`` (same shape as state; tmp: one row of channels)."""
    if code == SOE:
        _soe_next_integral(p, state, x, out)
        return
    for c in range(state.shape[0]):
        for j in range(state.shape[1]):
            scratch[c, j] = state[c, j]
    frac_step(code, p, scratch, x, out, tmp)


@kernel
def frac_apply(code, p, state, xs, out_i, out_d):
    """Run frac_step over a (T, channels) array, row by row."""
    for k in range(xs.shape[0]):
        frac_step(code, p, state, xs[k], out_i[k], out_d[k])
