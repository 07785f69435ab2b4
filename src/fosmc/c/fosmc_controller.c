/* fosmc's controller runtime in C99: the loop step of fosmc.realtime.RealTimeController (estimator,
 * reference, nominal model, control law, actuator box), line by line the computation of fosmc's
 * compiled kernels, on the same packed vectors (P, L, S, X, the loop's lp and ls).
 *
 * Every offset and code comes from fosmc_layout.h, which `fosmc export c` writes from fosmc's own
 * layouts; this file holds no layout of its own. The numbers of one config are in fosmc_params.c.
 * Allocation-free, no mutable globals: the whole state is the caller's fosmc_state.
 *
 * The Python kernel each function mirrors is named in its comment (module:function). */

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "fosmc_controller.h"
#include "fosmc_layout.h"

#if FOSMC_IS_FLOAT
#define F_POW powf
#define F_EXP expf
#define F_LOG logf
#define F_SQRT sqrtf
#define F_ABS fabsf
#define F_SIN sinf
#define F_COS cosf
#define F_TANH tanhf
#else
#define F_POW pow
#define F_EXP exp
#define F_LOG log
#define F_SQRT sqrt
#define F_ABS fabs
#define F_SIN sin
#define F_COS cos
#define F_TANH tanh
#endif
#define FR(x) ((fosmc_real)(x))
#define F_INF ((fosmc_real)INFINITY)

extern const fosmc_real fosmc_params_P[];
extern const long fosmc_params_L[];
extern const fosmc_real fosmc_params_S0[];
extern const fosmc_real fosmc_params_R[];
extern const fosmc_real fosmc_params_nominal[];
extern const fosmc_real fosmc_params_limit[];
extern const fosmc_real fosmc_params_lp[];

typedef fosmc_real real;

/* Python's min(a, b) and max(a, b) on floats (the first argument unless the second compares less / greater) */
static inline real min2(real a, real b) { return b < a ? b : a; }
static inline real max2(real a, real b) { return b > a ? b : a; }
static inline real sign0(real x) { return x > FR(0) ? FR(1) : (x < FR(0) ? FR(-1) : FR(0)); }
/* Coulomb friction fc sign(v), or the smooth model fc tanh(v / eps) for eps > 0 (models:_coulomb) */
static inline real coulomb(real fc, real v, real eps) { return eps > FR(0) ? fc * F_TANH(v / eps) : fc * sign0(v); }

/* ---- signed powers and switching (signed_power) ----------------------------------------------- */

static real sig(real x, real a)
{
    if (x > FR(0)) return F_POW(x, a);
    if (x < FR(0)) return -F_POW(-x, a);
    return FR(0);
}

static void sig_pair(real x, real a, real b, real *pa, real *pb)
{
    real la;
    if (x == FR(0)) { *pa = FR(0); *pb = FR(0); return; }
    la = F_LOG(F_ABS(x));
    *pa = F_EXP(a * la);
    *pb = F_EXP(b * la);
    if (x < FR(0)) { *pa = -*pa; *pb = -*pb; }
}

static real switching(real s, long code, real width)
{
    if (code == SW_SIGN) return sign0(s);
    if (code == SW_SAT) {
        real r = s / width;
        if (r > FR(1)) return FR(1);
        if (r < FR(-1)) return FR(-1);
        return r;
    }
    return F_TANH(s / width);
}

/* ---- the law's packed vectors (controllers.layout, controllers.blocks) ------------------------ */

static long code_of(const long *L, int i) { return L[LAYOUT_HEADER + i]; }
static long param_row(const long *L, int i) { return LAYOUT_HEADER + L[1] + 3 * i; }
static long state_row(const long *L, int i) { return LAYOUT_HEADER + L[1] + 3 * L[2] + 3 * i; }
static const real *param(const real *P, const long *L, int i) { return P + L[param_row(L, i)]; }
static real *state(real *S, const long *L, int i) { return S + L[state_row(L, i)]; }
static long state_cols(const long *L, int i) { return L[state_row(L, i) + 2]; }

/* ---- fractional operators (fractional.kernels); state: (channels, cols) row-major ------------- */

/* The sums over the exponential modes are added in the order of fosmc's compiled kernels on x86-64,
   whose reassociating loops run in SUM_LANES vector lanes (AVX2: 4 doubles): lane l adds the terms
   j = l (mod SUM_LANES) of the whole groups, the lanes are reduced as (l0 + l2) + (l1 + l3), and the
   remaining terms follow one by one. The same rounding, so the replayed torques match to the bit where
   the simulated kernels ran this way (any order is as exact: this one makes the proof sharper). */
#define SUM_LANES 4
static inline real lane_sum(const real *lane) { return (lane[0] + lane[2]) + (lane[1] + lane[3]); }

/* one mode j of one channel: its terms of the two sums, and its history advanced to t_n+1 */
static inline void soe_mode(const real *p, real *s, long K, long j, real fp, real df, real slope, real *ti, real *td)
{
    long hi = SOE_STATE_HEADER + j, hd = SOE_STATE_HEADER + K + j;
    real vi = s[hi], vd = s[hd], wj = p[SOE_HEADER + j], ej = p[SOE_HEADER + K + j], aj = p[SOE_HEADER + 2 * K + j];
    *ti = wj * vi;
    *td = wj * vd;
    s[hi] = ej * vi + aj * fp + p[SOE_HEADER + 3 * K + j] * df;
    s[hd] = ej * vd + aj * slope;
}

static void soe_step(const real *p, real *st, long cols, long ch, const real *x, real *oi, real *od)
{
    real b = p[0], h = p[1];
    long K = (long)p[2], whole = K - K % SUM_LANES, c, j, l;
    real c_i0 = p[3], c_i1 = p[4], c_d0 = p[5], c_k = p[6], d0 = p[7];
    real n = st[0], k_t;
    if (n == FR(0)) {
        for (c = 0; c < ch; c++) {
            oi[c] = FR(0);
            od[c] = d0 * x[c];
            st[c * cols] = FR(1);
            st[c * cols + 1] = x[c];
            st[c * cols + 2] = x[c];
        }
        return;
    }
    k_t = c_k * F_POW(n * h, -b);  /* the exact RL start term f0 t_n^-b / Gamma(1 - b) */
    for (c = 0; c < ch; c++) {
        real *s = st + c * cols;
        real f = x[c], fp = s[1], df = f - fp, slope = df / h, acc_i, acc_d, ti, td;
        real lane_i[SUM_LANES] = {FR(0)}, lane_d[SUM_LANES] = {FR(0)};
        /* one pass over the modes: read the history at t_n, then advance it */
        for (j = 0; j < whole; j += SUM_LANES)
            for (l = 0; l < SUM_LANES; l++) {
                soe_mode(p, s, K, j + l, fp, df, slope, &ti, &td);
                lane_i[l] += ti;
                lane_d[l] += td;
            }
        acc_i = lane_sum(lane_i);
        acc_d = lane_sum(lane_d);
        for (j = whole; j < K; j++) {
            soe_mode(p, s, K, j, fp, df, slope, &ti, &td);
            acc_i += ti;
            acc_d += td;
        }
        oi[c] = c_i0 * f - c_i1 * df + acc_i;
        od[c] = s[2] * k_t + c_d0 * df + acc_d;
        s[0] = n + FR(1);
        s[1] = f;
    }
}

static void gl_step(const real *p, real *st, long cols, long ch, const real *x, real *oi, real *od)
{
    real h = p[1], h_a = p[3], c_sum = p[4];
    long K = (long)p[2], c0 = GL_HEADER, r0 = GL_HEADER + K, c, j;
    for (c = 0; c < ch; c++) {
        real *s = st + c * cols;
        real f = x[c], val, lane[SUM_LANES] = {FR(0)}, acc;
        long whole = K - K % SUM_LANES;
        for (j = 0; j < whole; j++) {
            real t = p[r0 + j] * s[1 + j] + f;
            s[1 + j] = t;
            lane[j % SUM_LANES] += p[c0 + j] * t;
        }
        acc = lane_sum(lane);
        for (j = whole; j < K; j++) {
            real t = p[r0 + j] * s[1 + j] + f;
            s[1 + j] = t;
            acc += p[c0 + j] * t;
        }
        val = h_a * (f + acc - c_sum * f);
        oi[c] = val;
        od[c] = (val - s[0]) / h;
        s[0] = val;
    }
}

static real cascade(const real *p, long off, long S, real *s, long soff, real u)
{
    long k;
    for (k = 0; k < S; k++) {
        real a = p[off + 3 * k], g0 = p[off + 3 * k + 1], g1 = p[off + 3 * k + 2];
        real y = a * s[soff + S + k] + g0 * u + g1 * s[soff + k];
        s[soff + k] = u;
        s[soff + S + k] = y;
        u = y;
    }
    return u;
}

static void oustaloup_step(const real *p, real *st, long cols, long ch, const real *x, real *oi, real *od)
{
    long S = (long)p[2], c;
    real g_i = p[3], g_d = p[4];
    for (c = 0; c < ch; c++) {
        real *s = st + c * cols;
        oi[c] = g_i * cascade(p, OUS_HEADER, S, s, 0, x[c]);
        od[c] = g_d * cascade(p, OUS_HEADER + 3 * S, S, s, 2 * S, x[c]);
    }
}

/* gl-window: gl-direct's weights over the last N samples, newest first (sample m kept at 1 + m % N) */
static void gl_window_step(const real *p, real *st, long cols, long ch, const real *x, real *oi, real *od)
{
    long N = (long)p[2], n = (long)st[0], now = n % N, count = n + 1 < N ? n + 1 : N, c, k;
    real h_a = p[3], h_b = p[4];
    for (c = 0; c < ch; c++) {
        real *s = st + c * cols, acc_i = FR(0), acc_d = FR(0);
        s[1 + now] = x[c];
        for (k = 0; k < count; k++) {
            long j = now - k < 0 ? now - k + N : now - k;
            acc_i += p[DIRECT_HEADER + k] * s[1 + j];
            acc_d += p[DIRECT_HEADER + N + k] * s[1 + j];
        }
        oi[c] = h_a * acc_i;
        od[c] = h_b * acc_d;
        s[0] = (real)(n + 1);
    }
}

/* out_i <- I^(1-b) x, out_d <- D^b x for every channel (frac_step); the exporter admits only these methods */
static void frac_step(long method, const real *p, real *st, long cols, long ch, const real *x, real *oi, real *od)
{
    if (method == METHOD_SOE) soe_step(p, st, cols, ch, x, oi, od);
    else if (method == METHOD_GL) gl_step(p, st, cols, ch, x, oi, od);
    else if (method == METHOD_GL_WINDOW) gl_window_step(p, st, cols, ch, x, oi, od);
    else oustaloup_step(p, st, cols, ch, x, oi, od);
}

/* I^(1-b) at the next sample if it repeated x, without advancing st (next_integral) */
static void next_integral(long method, const real *p, const real *st, real *scratch, long cols, long ch, const real *x,
                          real *out, real *tmp)
{
    long c, j;
    if (method == METHOD_SOE) {
        long K = (long)p[2];
        long whole = K - K % SUM_LANES;
        for (c = 0; c < ch; c++) {
            const real *hist = st + c * cols + SOE_STATE_HEADER;
            real lane[SUM_LANES] = {FR(0)}, acc;
            for (j = 0; j < whole; j++) lane[j % SUM_LANES] += p[SOE_HEADER + j] * hist[j];
            acc = lane_sum(lane);
            for (j = whole; j < K; j++) acc += p[SOE_HEADER + j] * hist[j];
            out[c] = p[3] * x[c] + acc;
        }
        return;
    }
    memcpy(scratch, st, (size_t)(ch * cols) * sizeof(real));
    frac_step(method, p, scratch, cols, ch, x, out, tmp);
}

/* ---- the fractional sliding-mode laws' blocks (controllers.blocks) ---------------------------- */

typedef struct {
    const real *gains, *eta, *op;
    real h, boundary_layer;
    int adaptive, caputo;
    long switching, method, cols;
    real *frac, *frac_caputo, *z, *g_prev, *xi, *x0, *counter, *work;
} fsmc_blocks;

static fsmc_blocks fsmc_unpack(const real *P, const long *L, real *S)
{
    fsmc_blocks b;
    const real *step = param(P, L, FSMC_P_STEP);
    b.gains = param(P, L, FSMC_P_GAINS);
    b.eta = param(P, L, FSMC_P_ETA);
    b.h = step[STEP_H];
    b.boundary_layer = step[STEP_BOUNDARY_LAYER];
    b.op = param(P, L, FSMC_P_FRACTIONAL);
    b.adaptive = code_of(L, FSMC_C_ADAPTIVE) != 0;
    b.switching = code_of(L, FSMC_C_SWITCHING);
    b.caputo = code_of(L, FSMC_C_CAPUTO) != 0;
    b.method = code_of(L, FSMC_C_METHOD);
    b.frac = state(S, L, FSMC_S_FRAC);
    b.cols = state_cols(L, FSMC_S_FRAC);
    b.frac_caputo = state(S, L, FSMC_S_FRAC_CAPUTO);
    b.z = state(S, L, FSMC_S_Z);
    b.g_prev = state(S, L, FSMC_S_G_PREV);
    b.xi = state(S, L, FSMC_S_XI);
    b.x0 = state(S, L, FSMC_S_X0);
    b.counter = state(S, L, FSMC_S_COUNTER);
    b.work = state(S, L, FSMC_S_WORK);
    return b;
}

#define ROW(m, r) ((m) + (r) * FOSMC_N)

/* e1, e1', e2 (9) and the mu-terms of e2' (surface_errors) */
static void surface_errors(const real *q, const real *dq, const real *qd, const real *dqd, real mu1, real mu2,
                           real mu11, real mu22, real *e1, real *de1, real *e2, real *dterm)
{
    int i;
    for (i = 0; i < FOSMC_N; i++) {
        real p11, p22;
        e1[i] = q[i] - qd[i];
        de1[i] = dq[i] - dqd[i];
        sig_pair(e1[i], mu11, mu22, &p11, &p22);
        e2[i] = de1[i] + mu1 * p11 + mu2 * p22;
        dterm[i] = e1[i] == FR(0) ? FR(0) : (mu1 * mu11 * p11 + mu2 * mu22 * p22) / e1[i] * de1[i];
    }
}

/* rho = xi1 + xi2 ||q|| + xi3 ||dq||^2 (robust_gain) */
static real robust_gain(const real *xi, const real *q, const real *dq, real *nq, real *ndq2)
{
    int i;
    real a = FR(0), b = FR(0);
    for (i = 0; i < FOSMC_N; i++) {
        a += q[i] * q[i];
        b += dq[i] * dq[i];
    }
    *nq = F_SQRT(a);
    *ndq2 = b;
    return xi[0] + xi[1] * *nq + xi[2] * b;
}

static real norm(const real *s)
{
    int i;
    real a = FR(0);
    for (i = 0; i < FOSMC_N; i++) a += s[i] * s[i];
    return F_SQRT(a);
}

static void fractional_pair(const fsmc_blocks *b, int x_row)
{
    int i;
    real *w = b->work;
    frac_step(b->method, b->op, b->frac, b->cols, FOSMC_N, ROW(w, x_row), ROW(w, W_FI), ROW(w, W_FD));
    if (b->caputo) {
        if (b->counter[0] == FR(0))
            for (i = 0; i < FOSMC_N; i++) b->x0[i] = ROW(w, x_row)[i];
        for (i = 0; i < FOSMC_N; i++) ROW(w, W_SHIFT)[i] = ROW(w, x_row)[i] - b->x0[i];
        frac_step(b->method, b->op, b->frac_caputo, b->cols, FOSMC_N, ROW(w, W_SHIFT), ROW(w, W_TMP), ROW(w, W_FD));
    }
}

/* tau = b0 - M0 w (apply_mass) */
static void apply_mass(const real *M0, const real *b0, const real *w, real *tau)
{
    int i, j;
    for (i = 0; i < FOSMC_N; i++) {
        real acc = FR(0);
        for (j = 0; j < FOSMC_N; j++) acc += M0[i * FOSMC_N + j] * w[j];
        tau[i] = b0[i] - acc;
    }
}

/* tau, the estimates used, then the explicit Euler step of (27) and the counter (finish) */
static void finish(const fsmc_blocks *b, real *X, const real *w, real nq, real ndq2)
{
    int k;
    const real *s = X + IO_S;
    apply_mass(X + IO_M0, X + IO_B0, w, X + IO_TAU);
    for (k = 0; k < 3; k++) X[IO_XI + k] = b->xi[k];
    if (b->adaptive) {
        real ns = norm(s);
        b->xi[0] += b->h * b->eta[0] * ns;
        b->xi[1] += b->h * b->eta[1] * ns * nq;
        b->xi[2] += b->h * b->eta[2] * ns * ndq2;
    }
    b->counter[0] += FR(1);
}

/* ---- the semi-implicit discretisation (controllers.implicit_blocks) --------------------------- */

typedef struct {
    const real *ip, *limits;
    real *governor, *saturated, *tau_prev, *probe, *iw;
} implicit_blocks;

static implicit_blocks implicit_unpack(const real *P, const long *L, real *S)
{
    implicit_blocks b;
    b.ip = param(P, L, FSMC_P_IMPLICIT);
    b.limits = param(P, L, FSMC_P_LIMITS);
    b.governor = state(S, L, FSMC_S_GOVERNOR);
    b.saturated = state(S, L, FSMC_S_SATURATED);
    b.tau_prev = state(S, L, FSMC_S_TAU_PREV);
    b.probe = state(S, L, FSMC_S_PROBE);
    b.iw = state(S, L, FSMC_S_IWORK);
    return b;
}

static real root_from_the_right(real rho, real hs4, real hs5, real g1, real g2)
{
    real p = FR(1) / g1, e = g2 / g1, y = F_POW(rho, g1);
    int it;
    for (it = 0; it < 80; it++) {
        real x = F_POW(y, p), ye = F_POW(y, e);
        real f = x + hs4 * y + hs5 * ye - rho;
        real dy = f / ((p * x + hs5 * e * ye) / y + hs4);
        real y_new = y - dy;
        int done;
        if (!(y_new > FR(0))) y_new = FR(0.5) * y;
        done = F_ABS(dy) <= FR(1e-15) * y;
        y = y_new;
        if (done) break;
    }
    return F_POW(y, p);
}

static real root_of_quadratic(real r, real a, real c) { return FR(2) * r / (a + F_SQRT(a * a + FR(4) * c * r)); }

/* x > 0 with x + a sqrt(x) + b x^g2 = rho (_root_half_power); tangent: (3, n) rows, column i */
static real root_half_power(real rho, real a, real b, real g2, real *tangent, int i)
{
    const real tol = FR(1e-8);
    int linear = g2 == FR(1), it;
    real half_curvature = FR(0.5) * g2 * (g2 - FR(1));
    real sixth_third = g2 * (g2 - FR(1)) * F_ABS(g2 - FR(2)) / FR(6);
    real xt = ROW(tangent, 0)[i], vt = ROW(tangent, 1)[i], wt = ROW(tangent, 2)[i], x = FR(0);
    for (it = 0; it < 60; it++) {
        real p, p1, r, c, y;
        if (xt > FR(0)) {
            p = b * xt * vt;
            p1 = g2 * b * vt;
        } else {
            p = FR(0);
            p1 = linear ? b : FR(0);
        }
        r = rho - p + p1 * xt;
        c = FR(1) + p1;
        y = root_of_quadratic(r, a, c);
        x = y * y;
        if (!(x > FR(0))) return FR(0);  /* the root underflows */
        if (linear) break;
        if (xt > FR(0)) {
            real d = x - xt, m = min2(x, xt), p2, dy, y2;
            if ((x <= xt || g2 <= FR(2)) && half_curvature * p * d * d <= tol * x * m * m) break;
            p2 = FR(2) * half_curvature * b * wt;
            dy = FR(-0.5) * p2 * d * d / (FR(2) * c * y + a);
            y2 = y + dy;
            if (g2 <= FR(3) && y2 > FR(0)) {
                real x2 = y2 * y2, d2 = x2 - xt, m2 = min2(x2, xt), cube = m2 * m2 * m2;
                real bound = sixth_third * p * F_ABS(d2 * d2 * d2)
                             + (FR(0.5) * p2 * F_ABS(d2 * d2 - d * d) + c * dy * dy) * cube;
                if (bound <= tol * x2 * cube) {
                    x = x2;
                    break;
                }
            }
        }
        xt = x;
        vt = F_EXP((g2 - FR(1)) * F_LOG(x));
        wt = vt / x;
    }
    ROW(tangent, 0)[i] = xt;
    ROW(tangent, 1)[i] = vt;
    ROW(tangent, 2)[i] = wt;
    return x;
}

/* s* = r - h [sigma4 s*^[g1] + sigma5 s*^[g2] + K zeta], zeta in Sgn(s*) (reaching) */
static real reaching(real r, real hk, real hs4, real hs5, real g1, real g2, real *tangent, int i, real *zeta)
{
    real rho = F_ABS(r) - hk, sgn, c2a, c2b, c3a, c3b, x;
    int linear, it;
    if (rho <= FR(0)) {
        *zeta = hk > FR(0) ? r / hk : FR(0);
        return FR(0);
    }
    sgn = r > FR(0) ? FR(1) : FR(-1);
    *zeta = sgn;
    if (g1 == FR(0.5) && g2 >= FR(1)) return sgn * root_half_power(rho, hs4, hs5, g2, tangent, i);
    c2a = g1 * (g1 - FR(1));
    c2b = g2 * (g2 - FR(1));
    c3a = c2a * (g1 - FR(2));
    c3b = c2b * (g2 - FR(2));
    x = rho;
    linear = g2 == FR(1);
    for (it = 0; it < 8; it++) {
        real lx = F_LOG(x);
        real p1 = hs4 * F_EXP(g1 * lx);
        real p2 = hs5 * (linear ? x : F_EXP(g2 * lx));
        real f = x + p1 + p2 - rho;
        real ix = FR(1) / x;
        real d1 = FR(1) + (g1 * p1 + g2 * p2) * ix;
        real id1 = FR(1) / d1;
        real a2 = FR(0.5) * (c2a * p1 + c2b * p2) * ix * ix * id1;
        real a3 = (c3a * p1 + c3b * p2) * ix * ix * ix * id1 * (FR(1) / FR(6));
        real dx = f * id1 / (FR(1) - f * id1 * a2);
        real x_new = x - dx, adx;
        if (!(FR(0) < x_new && x_new <= rho)) break;
        adx = F_ABS(dx);
        if (F_ABS(a3 - a2 * a2) * adx * adx * adx <= FR(1e-8) * x_new) return sgn * x_new;
        x = x_new;
    }
    return sgn * root_from_the_right(rho, hs4, hs5, g1, g2);
}

/* x <- A^-1 b by Gaussian elimination with partial pivoting; A (n x n, row stride n) and b overwritten (_solve) */
static void solve(real *A, real *b, real *x)
{
    const int n = FOSMC_N;
    int c, r, j;
    for (c = 0; c < n; c++) {
        int piv = c;
        real d;
        for (r = c + 1; r < n; r++)
            if (F_ABS(A[r * n + c]) > F_ABS(A[piv * n + c])) piv = r;
        if (piv != c) {
            real t;
            for (j = 0; j < n; j++) {
                t = A[c * n + j];
                A[c * n + j] = A[piv * n + j];
                A[piv * n + j] = t;
            }
            t = b[c];
            b[c] = b[piv];
            b[piv] = t;
        }
        d = A[c * n + c];
        for (r = c + 1; r < n; r++) {
            real f = A[r * n + c] / d;
            if (f != FR(0)) {
                for (j = c; j < n; j++) A[r * n + j] -= f * A[c * n + j];
                b[r] -= f * b[c];
            }
        }
    }
    for (c = n - 1; c >= 0; c--) {
        real acc = b[c];
        for (j = c + 1; j < n; j++) acc -= A[c * n + j] * x[j];
        x[c] = acc / A[c * n + c];
    }
}

/* H = M0^-2 and M0^-1 into the scratch rows (_metric) */
static void metric(const real *M0, real *w)
{
    const int n = FOSMC_N;
    real *A = ROW(w, IW_MATRICES), *Minv = ROW(w, IW_MATRICES + n), *H = ROW(w, IW_MATRICES + 2 * n);
    int col, i, j, k;
    for (col = 0; col < n; col++) {
        for (i = 0; i < n; i++) {
            for (j = 0; j < n; j++) A[i * n + j] = M0[i * n + j];
            ROW(w, IW_RHS)[i] = i == col ? FR(1) : FR(0);
        }
        solve(A, ROW(w, IW_RHS), ROW(w, IW_DNEW));
        for (i = 0; i < n; i++) Minv[i * n + col] = ROW(w, IW_DNEW)[i];
    }
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            real acc = FR(0);
            for (k = 0; k < n; k++) acc += Minv[i * n + k] * Minv[k * n + j];
            H[i * n + j] = acc;
        }
}

/* tau <- the point of the box [LO, HI] nearest to TAU_U, per joint or in the acceleration metric (project_box) */
static int project_box(const real *M0, long how, real *w, real *tau, real *saturated)
{
    const int n = FOSMC_N;
    real *tu = ROW(w, IW_TAU_U), *lo = ROW(w, IW_LO), *hi = ROW(w, IW_HI);
    real *d = ROW(w, IW_D), *dnew = ROW(w, IW_DNEW), *active = ROW(w, IW_ACTIVE), *g = ROW(w, IW_GRAD);
    real *rhs = ROW(w, IW_RHS);
    int inside = 1, i, j, it;
    for (i = 0; i < n; i++)
        if (!(lo[i] <= tu[i] && tu[i] <= hi[i])) inside = 0;
    if (inside) {
        for (i = 0; i < n; i++) {
            tau[i] = tu[i];
            saturated[i] = FR(0);
        }
        return 0;
    }
    for (i = 0; i < n; i++) {  /* start from per-joint clipping, a feasible point */
        active[i] = tu[i] > hi[i] ? FR(1) : (tu[i] < lo[i] ? FR(-1) : FR(0));
        d[i] = active[i] > FR(0) ? hi[i] - tu[i] : (active[i] < FR(0) ? lo[i] - tu[i] : FR(0));
    }
    if (how == PROJECTION_ACCELERATION) {
        real *A = ROW(w, IW_MATRICES), *H = ROW(w, IW_MATRICES + 2 * n);
        metric(M0, w);
        for (it = 0; it < 4 * n + 8; it++) {
            real t = FR(1), side = FR(0), violation = FR(0), gmax = FR(0);
            int block = -1, worst = -1;
            for (i = 0; i < n; i++) {  /* minimise over the free joints with the active ones held */
                for (j = 0; j < n; j++)
                    A[i * n + j] = active[i] != FR(0) ? (i == j ? FR(1) : FR(0)) : H[i * n + j];
                rhs[i] = active[i] != FR(0) ? d[i] : FR(0);
            }
            solve(A, rhs, dnew);
            for (i = 0; i < n; i++) {
                if (active[i] == FR(0)) {
                    real step = dnew[i] - d[i];
                    if (d[i] + step < lo[i] - tu[i] && step < FR(0)) {
                        real ti = (lo[i] - tu[i] - d[i]) / step;
                        if (ti < t) { t = ti; block = i; side = FR(-1); }
                    } else if (d[i] + step > hi[i] - tu[i] && step > FR(0)) {
                        real ti = (hi[i] - tu[i] - d[i]) / step;
                        if (ti < t) { t = ti; block = i; side = FR(1); }
                    }
                }
            }
            for (i = 0; i < n; i++)
                if (active[i] == FR(0)) d[i] += t * (dnew[i] - d[i]);
            if (block >= 0) {
                active[block] = side;
                d[block] = (side > FR(0) ? hi[block] : lo[block]) - tu[block];
                continue;
            }
            for (i = 0; i < n; i++) {
                real acc = FR(0);
                for (j = 0; j < n; j++) acc += H[i * n + j] * d[j];
                g[i] = acc;
                gmax = max2(gmax, F_ABS(acc));
            }
            for (i = 0; i < n; i++) {  /* a bound that pushes the wrong way is released */
                real v = g[i] * active[i];
                if (v > violation) { worst = i; violation = v; }
            }
            if (worst < 0 || violation <= FR(1e-12) * gmax) break;
            active[worst] = FR(0);
        }
    }
    for (i = 0; i < n; i++) {
        if (active[i] > FR(0)) tau[i] = hi[i];
        else if (active[i] < FR(0)) tau[i] = lo[i];
        else tau[i] = min2(max2(tu[i] + d[i], lo[i]), hi[i]);
        saturated[i] = active[i] != FR(0) ? FR(1) : FR(0);
    }
    return 1;
}

/* the reference the law tracks: q_d, or the governor's offset steered to 0 (governed_reference) */
static void governed_reference(real A, real V, real h, int first, real *gov, const real *X, real *qr, real *dqr,
                               real *ddqr)
{
    const real *q = X + IO_Q, *dq = X + IO_DQ, *qd = X + IO_QD, *dqd = X + IO_DQD, *ddqd = X + IO_DDQD;
    int i;
    if (!(A > FR(0))) {
        for (i = 0; i < FOSMC_N; i++) {
            qr[i] = qd[i];
            dqr[i] = dqd[i];
            ddqr[i] = ddqd[i];
        }
        return;
    }
    if (first)
        for (i = 0; i < FOSMC_N; i++) {
            ROW(gov, 0)[i] = q[i] - qd[i];
            ROW(gov, 1)[i] = dq[i] - dqd[i];
        }
    for (i = 0; i < FOSMC_N; i++) {
        real e = ROW(gov, 0)[i], v = ROW(gov, 1)[i], a = F_ABS(e);
        real vt = min2(min2(V, F_SQRT(A * a)), a / h), u;
        if (e > FR(0)) vt = -vt;
        u = min2(max2((vt - v) / h, -A), A);
        qr[i] = qd[i] + e;
        dqr[i] = dqd[i] + v;
        ddqr[i] = ddqd[i] + u;
        if (a / h <= min2(V, F_SQRT(A * a)) && F_ABS(vt - v) <= A * h) {  /* lands on 0: at rest there */
            ROW(gov, 0)[i] = FR(0);
            ROW(gov, 1)[i] = FR(0);
        } else {
            v = v + h * u;
            ROW(gov, 0)[i] = e + h * v;
            ROW(gov, 1)[i] = v;
        }
    }
}

/* tau_u = b0 + M0 acc projected onto the torque and rate box (apply_box) */
static int apply_box(const real *X, const real *acc, real *tau, const implicit_blocks *ib, real h)
{
    const real *M0 = X + IO_M0, *b0 = X + IO_B0;
    real *w = ib->iw, *tau_u = ROW(w, IW_TAU_U), *lo = ROW(w, IW_LO), *hi = ROW(w, IW_HI);
    real rate = ib->ip[IP_RATE_LIMIT];
    int i, j, boxed;
    for (i = 0; i < FOSMC_N; i++) {
        real t = b0[i];
        for (j = 0; j < FOSMC_N; j++) t += M0[i * FOSMC_N + j] * acc[j];
        tau_u[i] = t;
        lo[i] = -ib->limits[i];
        hi[i] = ib->limits[i];
        if (rate < F_INF) {
            lo[i] = max2(lo[i], ib->tau_prev[i] - rate * h);
            hi[i] = min2(hi[i], ib->tau_prev[i] + rate * h);
        }
    }
    boxed = project_box(M0, (long)ib->ip[IP_PROJECTION], w, tau, ib->saturated);
    for (i = 0; i < FOSMC_N; i++) ib->tau_prev[i] = tau[i];
    return boxed;
}

/* log xi, then advance it outside the dead zone, frozen while the box acts with anti-windup (adapt) */
static void adapt_implicit(const real *ip, int boxed, int adaptive, const real *eta, real h, real *xi, real *X,
                           real nq, real ndq2, int is_short)
{
    int j;
    for (j = 0; j < 3; j++) X[IO_XI + j] = xi[j];
    if (adaptive && !(ip[IP_ANTI_WINDUP] != FR(0) && boxed)) {
        real ns = norm(X + IO_S);
        if (is_short && ns > ip[IP_DEAD_ZONE]) {
            real leak = FR(1) + h * ip[IP_LEAKAGE];
            for (j = 0; j < 3; j++) {
                real phi = j == 0 ? FR(1) : (j == 1 ? nq : ndq2);
                xi[j] = min2(max2((xi[j] + h * eta[j] * phi * ns) / leak, FR(0)), ip[IP_XI_MAX + j]);
            }
        }
    }
}

/* (sigma at sample k, at k + 1), rising over `ramp` seconds (sigma_ramp) */
static void sigma_ramp(real sigma, real ramp, real k, real h, real *now, real *next)
{
    if (ramp > FR(0)) {
        *now = sigma * min2(FR(1), k * h / ramp);
        *next = sigma * min2(FR(1), (k + FR(1)) * h / ramp);
    } else {
        *now = sigma;
        *next = sigma;
    }
}

/* ---- the integral-surface laws: FoIFxTSM, AFoIFxTSM, R-A, FxTSM (controllers.integral_surface) - */

static void integral_surface_step(const real *P, const long *L, real *S, real *X)
{
    fsmc_blocks b = fsmc_unpack(P, L, S);
    const real *g = b.gains, *q = X + IO_Q, *dq = X + IO_DQ, *ddqd = X + IO_DDQD;
    real sigma1 = g[SURF_SIGMA1], sigma2 = g[SURF_SIGMA2], sigma3 = g[SURF_SIGMA3];
    real alpha1 = g[SURF_ALPHA1], alpha2 = g[SURF_ALPHA2];
    real mu1 = g[SURF_MU1], mu2 = g[SURF_MU2], mu11 = g[SURF_MU11], mu22 = g[SURF_MU22];
    real sigma4 = g[SURF_SIGMA4], sigma5 = g[SURF_SIGMA5], gamma1 = g[SURF_GAMMA1], gamma2 = g[SURF_GAMMA2];
    real *w = b.work, *e2 = ROW(w, W_E2), *dterm = ROW(w, W_SHIFT2), *frac_i, *frac_d, *acc;
    real rho, nq, ndq2;
    int i;
    surface_errors(q, dq, X + IO_QD, X + IO_DQD, mu1, mu2, mu11, mu22, ROW(w, W_E1), ROW(w, W_DE1), e2, dterm);
    fractional_pair(&b, W_E2);
    frac_i = ROW(w, W_FI);
    frac_d = ROW(w, W_FD);
    acc = ROW(w, W_W);
    rho = robust_gain(b.xi, q, dq, &nq, &ndq2);
    for (i = 0; i < FOSMC_N; i++) {
        real g1, g2, si, r1, r2;
        sig_pair(e2[i], alpha1, alpha2, &g1, &g2);
        if (b.counter[0] > FR(0)) {
            ROW(b.z, 0)[i] += FR(0.5) * b.h * (ROW(b.g_prev, 0)[i] + g1);
            ROW(b.z, 1)[i] += FR(0.5) * b.h * (ROW(b.g_prev, 1)[i] + g2);
        }
        ROW(b.g_prev, 0)[i] = g1;
        ROW(b.g_prev, 1)[i] = g2;
        si = e2[i] + sigma1 * ROW(b.z, 0)[i] + sigma2 * ROW(b.z, 1)[i] + sigma3 * frac_i[i];
        X[IO_S + i] = si;
        X[IO_E2 + i] = e2[i];
        sig_pair(si, gamma1, gamma2, &r1, &r2);
        acc[i] = sigma1 * g1 + sigma2 * g2 + sigma3 * frac_d[i] + dterm[i] - ddqd[i]
                 + rho * switching(si, b.switching, b.boundary_layer) + sigma4 * r1 + sigma5 * r2;
    }
    finish(&b, X, acc, nq, ndq2);
}

static void implicit_surface_step(const real *P, const long *L, real *S, real *X)
{
    fsmc_blocks b = fsmc_unpack(P, L, S);
    implicit_blocks ib = implicit_unpack(P, L, S);
    const real *g = b.gains, *ip = ib.ip, *q = X + IO_Q, *dq = X + IO_DQ;
    real sigma1 = g[SURF_SIGMA1], sigma2 = g[SURF_SIGMA2], sigma3 = g[SURF_SIGMA3];
    real alpha1 = g[SURF_ALPHA1], alpha2 = g[SURF_ALPHA2];
    real mu1 = g[SURF_MU1], mu2 = g[SURF_MU2], mu11 = g[SURF_MU11], mu22 = g[SURF_MU22];
    real sigma4 = g[SURF_SIGMA4], sigma5 = g[SURF_SIGMA5], gamma1 = g[SURF_GAMMA1], gamma2 = g[SURF_GAMMA2];
    int anti_windup = ip[IP_ANTI_WINDUP] != FR(0), is_short = 0, boxed, i;
    real k = b.counter[0], h = b.h;
    real *iw = ib.iw, *qr = ROW(iw, IW_QR), *dqr = ROW(iw, IW_DQR), *ddqr = ROW(iw, IW_DDQR), *ihat = ROW(iw, IW_IHAT);
    real *w = b.work, *e2 = ROW(w, W_E2), *dterm = ROW(w, W_SHIFT2), *frac_i = ROW(w, W_FI), *acc = ROW(w, W_W);
    real *tangent = ROW(iw, IW_TANGENT);
    real s3, s3n, rho, nq, ndq2, hk, bb;
    governed_reference(ip[IP_GOVERNOR_ACCELERATION], ip[IP_GOVERNOR_VELOCITY], h, k == FR(0), ib.governor, X, qr, dqr,
                       ddqr);
    surface_errors(q, dq, qr, dqr, mu1, mu2, mu11, mu22, ROW(w, W_E1), ROW(w, W_DE1), e2, dterm);
    frac_step(b.method, b.op, b.frac, b.cols, FOSMC_N, e2, frac_i, ROW(w, W_FD));
    next_integral(b.method, b.op, b.frac, ib.probe, b.cols, FOSMC_N, e2, ihat, ROW(w, W_TMP));
    sigma_ramp(sigma3, ip[IP_RAMP], k, h, &s3, &s3n);
    rho = robust_gain(b.xi, q, dq, &nq, &ndq2);
    hk = h * rho;
    bb = FR(1) + s3n * ip[IP_C_I];
    for (i = 0; i < FOSMC_N; i++) {
        real g1, g2, si, s_next, zeta, delta;
        sig_pair(e2[i], alpha1, alpha2, &g1, &g2);
        if (k > FR(0) && !(anti_windup && ib.saturated[i] != FR(0))) {
            ROW(b.z, 0)[i] += FR(0.5) * h * (ROW(b.g_prev, 0)[i] + g1);
            ROW(b.z, 1)[i] += FR(0.5) * h * (ROW(b.g_prev, 1)[i] + g2);
        }
        ROW(b.g_prev, 0)[i] = g1;
        ROW(b.g_prev, 1)[i] = g2;
        si = e2[i] + sigma1 * ROW(b.z, 0)[i] + sigma2 * ROW(b.z, 1)[i] + s3 * frac_i[i];
        X[IO_S + i] = si;
        X[IO_E2 + i] = e2[i];
        s_next = reaching(si, hk, h * sigma4, h * sigma5, gamma1, gamma2, tangent, i, &zeta);
        if (F_ABS(si) > hk) is_short = 1;
        delta = -((si - s_next) + h * (sigma1 * g1 + sigma2 * g2) + s3n * ihat[i] - s3 * frac_i[i]) / bb;
        acc[i] = delta / h + ddqr[i] - dterm[i];
    }
    boxed = apply_box(X, acc, X + IO_TAU, &ib, h);
    adapt_implicit(ip, boxed, b.adaptive, b.eta, h, b.xi, X, nq, ndq2, is_short);
    b.counter[0] += FR(1);
}

/* ---- AFTFOSMC, reconstruction R-B (controllers.aftfosmc) -------------------------------------- */

static void aftfosmc_step(const real *P, const long *L, real *S, real *X)
{
    fsmc_blocks b = fsmc_unpack(P, L, S);
    const real *g = b.gains, *q = X + IO_Q, *dq = X + IO_DQ, *qd = X + IO_QD, *dqd = X + IO_DQD, *ddqd = X + IO_DDQD;
    real lam = g[AFT_LAM], gam = g[AFT_GAMMA], k2 = g[AFT_K2], rho_e = g[AFT_RHO], k1 = g[AFT_K1];
    real *w = b.work, *de1 = ROW(w, W_DE1), *y = ROW(w, W_E2), *frac_i, *frac_d, *acc, rho, nq, ndq2;
    int i;
    for (i = 0; i < FOSMC_N; i++) {
        de1[i] = dq[i] - dqd[i];
        y[i] = sig(q[i] - qd[i], gam);
    }
    fractional_pair(&b, W_E2);
    frac_i = ROW(w, W_FI);
    frac_d = ROW(w, W_FD);
    acc = ROW(w, W_W);
    rho = robust_gain(b.xi, q, dq, &nq, &ndq2);
    for (i = 0; i < FOSMC_N; i++) {
        real si = de1[i] + lam * frac_i[i];
        X[IO_S + i] = si;
        X[IO_E2 + i] = FR(NAN);
        acc[i] = lam * frac_d[i] - ddqd[i] + rho * switching(si, b.switching, b.boundary_layer) + k2 * sig(si, rho_e)
                 + k1 * si;
    }
    finish(&b, X, acc, nq, ndq2);
}

static void implicit_aftfosmc_step(const real *P, const long *L, real *S, real *X)
{
    fsmc_blocks b = fsmc_unpack(P, L, S);
    implicit_blocks ib = implicit_unpack(P, L, S);
    const real *g = b.gains, *ip = ib.ip, *q = X + IO_Q, *dq = X + IO_DQ;
    real lam = g[AFT_LAM], gam = g[AFT_GAMMA], k2 = g[AFT_K2], rho_e = g[AFT_RHO], k1 = g[AFT_K1];
    real k = b.counter[0], h = b.h;
    real *iw = ib.iw, *qr = ROW(iw, IW_QR), *dqr = ROW(iw, IW_DQR), *ddqr = ROW(iw, IW_DDQR), *ihat = ROW(iw, IW_IHAT);
    real *w = b.work, *de1 = ROW(w, W_DE1), *y = ROW(w, W_E2), *frac_i = ROW(w, W_FI), *acc = ROW(w, W_W);
    real *tangent = ROW(iw, IW_TANGENT);
    real lk, lkn, rho, nq, ndq2, hk;
    int is_short = 0, boxed, i;
    governed_reference(ip[IP_GOVERNOR_ACCELERATION], ip[IP_GOVERNOR_VELOCITY], h, k == FR(0), ib.governor, X, qr, dqr,
                       ddqr);
    for (i = 0; i < FOSMC_N; i++) {
        de1[i] = dq[i] - dqr[i];
        y[i] = sig(q[i] - qr[i], gam);
    }
    frac_step(b.method, b.op, b.frac, b.cols, FOSMC_N, y, frac_i, ROW(w, W_FD));
    next_integral(b.method, b.op, b.frac, ib.probe, b.cols, FOSMC_N, y, ihat, ROW(w, W_TMP));
    sigma_ramp(lam, ip[IP_RAMP], k, h, &lk, &lkn);
    rho = robust_gain(b.xi, q, dq, &nq, &ndq2);
    hk = h * rho;
    for (i = 0; i < FOSMC_N; i++) {
        real si = de1[i] + lk * frac_i[i], zeta, s_next;
        X[IO_S + i] = si;
        X[IO_E2 + i] = FR(NAN);
        s_next = reaching(si, hk, h * k2, h * k1, rho_e, FR(1), tangent, i, &zeta);
        if (F_ABS(si) > hk) is_short = 1;
        acc[i] = ddqr[i] - ((si - s_next) + lkn * ihat[i] - lk * frac_i[i]) / h;
    }
    boxed = apply_box(X, acc, X + IO_TAU, &ib, h);
    adapt_implicit(ip, boxed, b.adaptive, b.eta, h, b.xi, X, nq, ndq2, is_short);
    b.counter[0] += FR(1);
}

/* ---- the classic laws: CTC, SMC, NTSM, ASMC, STA, ASTA (controllers.classic_blocks, ...) ------- */

typedef struct {
    const real *gains, *limits;
    real h;
    real *v, *saturated, *tangent, *work, *counter, *gain;
} classic_blocks;

static classic_blocks classic_unpack(const real *P, const long *L, real *S)
{
    classic_blocks b;
    b.gains = param(P, L, CLASSIC_P_GAINS);
    b.h = param(P, L, CLASSIC_P_STEP)[0];
    b.limits = param(P, L, CLASSIC_P_LIMITS);
    b.v = state(S, L, CLASSIC_S_V);
    b.saturated = state(S, L, CLASSIC_S_SATURATED);
    b.tangent = state(S, L, CLASSIC_S_TANGENT);
    b.work = state(S, L, CLASSIC_S_WORK);
    b.counter = state(S, L, CLASSIC_S_COUNTER);
    b.gain = state(S, L, CLASSIC_S_GAIN);
    return b;
}

/* tau = M0 a + b0; e2 NaN and xi 0 (inverse_dynamics) */
static void inverse_dynamics(real *X, const real *a)
{
    int i, j;
    for (i = 0; i < FOSMC_N; i++) {
        real t = X[IO_B0 + i];
        X[IO_E2 + i] = FR(NAN);
        for (j = 0; j < FOSMC_N; j++) t += X[IO_M0 + i * FOSMC_N + j] * a[j];
        X[IO_TAU + i] = t;
    }
    for (j = 0; j < 3; j++) X[IO_XI + j] = FR(0);
}

static real saturation(real s, real phi)
{
    if (phi > FR(0)) return min2(FR(1), max2(FR(-1), s / phi));
    return sign0(s);
}

static void clip_to_box(real *tau, const real *limits, real *saturated)
{
    int i;
    for (i = 0; i < FOSMC_N; i++) {
        real clipped = min2(max2(tau[i], -limits[i]), limits[i]);
        saturated[i] = clipped != tau[i] ? FR(1) : FR(0);
        tau[i] = clipped;
    }
}

/* gain += rate, kept >= floor, no increase on a saturated joint; gains of joints 1-3 logged as xi (adapt) */
static void classic_adapt(real *gain, const real *rate, real floor, const real *saturated, real *X)
{
    int i;
    for (i = 0; i < FOSMC_N; i++) {
        if (rate[i] > FR(0) && saturated[i] != FR(0)) continue;
        gain[i] = max2(floor, gain[i] + rate[i]);
    }
    for (i = 0; i < FOSMC_N && i < 3; i++) X[IO_XI + i] = gain[i];
}

static void ctc_step(const real *P, const long *L, real *S, real *X)
{
    classic_blocks b = classic_unpack(P, L, S);
    real kp = b.gains[CTC_KP], kd = b.gains[CTC_KD], ki = b.gains[CTC_KI], *a = ROW(b.work, 0);
    real *before = ROW(b.work, 1);
    int i;
    for (i = 0; i < FOSMC_N; i++) {
        real e = X[IO_Q + i] - X[IO_QD + i], de = X[IO_DQ + i] - X[IO_DQD + i];
        if (ki > FR(0)) {  /* PID: the running rectangle sum of e, current sample included */
            before[i] = b.v[i];
            b.v[i] += b.h * e;
            a[i] = X[IO_DDQD + i] - kd * de - kp * e - ki * b.v[i];
        } else {
            a[i] = X[IO_DDQD + i] - kd * de - kp * e;
        }
        X[IO_S + i] = de + (kp / kd) * e;
    }
    inverse_dynamics(X, a);
    if (ki > FR(0)) {  /* its own box; the integral of a clipped joint is not advanced */
        clip_to_box(X + IO_TAU, b.limits, b.saturated);
        for (i = 0; i < FOSMC_N; i++)
            if (b.saturated[i] != FR(0)) b.v[i] = before[i];
    }
    b.counter[0] += FR(1);
}

static void smc_step(const real *P, const long *L, real *S, real *X)
{
    classic_blocks b = classic_unpack(P, L, S);
    real lam = b.gains[SMC_LAM], k = b.gains[SMC_K], phi = b.gains[SMC_PHI], *a = ROW(b.work, 0);
    int i;
    for (i = 0; i < FOSMC_N; i++) {
        real e = X[IO_Q + i] - X[IO_QD + i], de = X[IO_DQ + i] - X[IO_DQD + i], si = de + lam * e;
        a[i] = X[IO_DDQD + i] - lam * de - k * saturation(si, phi);
        X[IO_S + i] = si;
    }
    inverse_dynamics(X, a);
    b.counter[0] += FR(1);
}

static void ntsm_step(const real *P, const long *L, real *S, real *X)
{
    classic_blocks b = classic_unpack(P, L, S);
    real beta = b.gains[NTSM_BETA], r = b.gains[NTSM_P] / b.gains[NTSM_Q], k = b.gains[NTSM_K];
    real phi = b.gains[NTSM_PHI], *a = ROW(b.work, 0);
    int i;
    for (i = 0; i < FOSMC_N; i++) {
        real e = X[IO_Q + i] - X[IO_QD + i], de = X[IO_DQ + i] - X[IO_DQD + i], si = e + sig(de, r) / beta;
        a[i] = X[IO_DDQD + i] - (beta / r) * sig(de, FR(2) - r) - k * saturation(si, phi);
        X[IO_S + i] = si;
    }
    inverse_dynamics(X, a);
    b.counter[0] += FR(1);
}

static void asmc_step(const real *P, const long *L, real *S, real *X)
{
    classic_blocks b = classic_unpack(P, L, S);
    const real *g = b.gains;
    real lam = g[ASMC_LAM], gamma = g[ASMC_GAMMA], eps = g[ASMC_EPS], k_min = g[ASMC_K_MIN], phi = g[ASMC_PHI];
    real *a = ROW(b.work, 0), *rate = ROW(b.work, 1), *k = b.gain;
    int i;
    for (i = 0; i < FOSMC_N; i++) {
        real e = X[IO_Q + i] - X[IO_QD + i], de = X[IO_DQ + i] - X[IO_DQD + i], si = de + lam * e;
        a[i] = X[IO_DDQD + i] - lam * de - k[i] * saturation(si, phi);
        rate[i] = b.h * gamma * F_ABS(si) * (F_ABS(si) > eps ? FR(1) : FR(-1));
        X[IO_S + i] = si;
    }
    inverse_dynamics(X, a);
    clip_to_box(X + IO_TAU, b.limits, b.saturated);
    classic_adapt(k, rate, k_min, b.saturated, X);
    b.counter[0] += FR(1);
}

static void sta_step(const real *P, const long *L, real *S, real *X)
{
    classic_blocks b = classic_unpack(P, L, S);
    real lam = b.gains[STA_LAM], k1 = b.gains[STA_K1], k2 = b.gains[STA_K2], *a = ROW(b.work, 0);
    int i;
    for (i = 0; i < FOSMC_N; i++) {
        real e = X[IO_Q + i] - X[IO_QD + i], de = X[IO_DQ + i] - X[IO_DQD + i], si = de + lam * e, sgn = sign0(si);
        a[i] = X[IO_DDQD + i] - lam * de - k1 * F_SQRT(F_ABS(si)) * sgn + b.v[i];
        b.v[i] -= b.h * k2 * sgn;
        X[IO_S + i] = si;
    }
    inverse_dynamics(X, a);
    b.counter[0] += FR(1);
}

static void implicit_sta_step(const real *P, const long *L, real *S, real *X)
{
    classic_blocks b = classic_unpack(P, L, S);
    real lam = b.gains[STA_LAM], k1 = b.gains[STA_K1], k2 = b.gains[STA_K2], h = b.h;
    real *a = ROW(b.work, 0), *zeta_of = ROW(b.work, 1);
    int i;
    for (i = 0; i < FOSMC_N; i++) {
        real e = X[IO_Q + i] - X[IO_QD + i], de = X[IO_DQ + i] - X[IO_DQD + i], si = de + lam * e, zeta, s_next;
        s_next = reaching(si + h * b.v[i], h * h * k2, h * k1, FR(0), FR(0.5), FR(1), b.tangent, i, &zeta);
        a[i] = X[IO_DDQD + i] - lam * de + (s_next - si) / h;
        X[IO_S + i] = si;
        zeta_of[i] = zeta;
    }
    inverse_dynamics(X, a);
    clip_to_box(X + IO_TAU, b.limits, b.saturated);
    for (i = 0; i < FOSMC_N; i++)
        if (b.saturated[i] == FR(0)) b.v[i] -= h * k2 * zeta_of[i];
    b.counter[0] += FR(1);
}

/* the torque clipped to the box; v and alpha advanced on the joints it did not clip (adaptive_twisting_torque) */
static void adaptive_twisting_torque(real *X, const classic_blocks *b, const real *a, const real *zeta,
                                     const real *rate, real h_beta_per_alpha, real alpha_min)
{
    int i;
    inverse_dynamics(X, a);
    clip_to_box(X + IO_TAU, b->limits, b->saturated);
    for (i = 0; i < FOSMC_N; i++)
        if (b->saturated[i] == FR(0)) b->v[i] -= h_beta_per_alpha * b->gain[i] * zeta[i];
    classic_adapt(b->gain, rate, alpha_min, b->saturated, X);
}

static void asta_step(const real *P, const long *L, real *S, real *X)
{
    classic_blocks b = classic_unpack(P, L, S);
    const real *g = b.gains;
    real lam = g[ASTA_LAM], omega = g[ASTA_OMEGA], mu = g[ASTA_MU], eps = g[ASTA_EPS], alpha_min = g[ASTA_ALPHA_MIN];
    real *a = ROW(b.work, 0), *rate = ROW(b.work, 1), *zeta_of = ROW(b.work, 2), *alpha = b.gain;
    int i;
    for (i = 0; i < FOSMC_N; i++) {
        real e = X[IO_Q + i] - X[IO_QD + i], de = X[IO_DQ + i] - X[IO_DQD + i], si = de + lam * e, sgn = sign0(si);
        a[i] = X[IO_DDQD + i] - lam * de - alpha[i] * F_SQRT(F_ABS(si)) * sgn + b.v[i];
        zeta_of[i] = sgn;
        rate[i] = b.h * omega * (F_ABS(si) > mu ? FR(1) : FR(-1));
        X[IO_S + i] = si;
    }
    adaptive_twisting_torque(X, &b, a, zeta_of, rate, b.h * FR(2) * eps, alpha_min);
    b.counter[0] += FR(1);
}

static void implicit_asta_step(const real *P, const long *L, real *S, real *X)
{
    classic_blocks b = classic_unpack(P, L, S);
    const real *g = b.gains;
    real lam = g[ASTA_LAM], omega = g[ASTA_OMEGA], mu = g[ASTA_MU], eps = g[ASTA_EPS], alpha_min = g[ASTA_ALPHA_MIN];
    real h = b.h, *a = ROW(b.work, 0), *rate = ROW(b.work, 1), *zeta_of = ROW(b.work, 2), *alpha = b.gain;
    int i;
    for (i = 0; i < FOSMC_N; i++) {
        real e = X[IO_Q + i] - X[IO_QD + i], de = X[IO_DQ + i] - X[IO_DQD + i], si = de + lam * e;
        real k1 = alpha[i], k2 = FR(2) * eps * alpha[i], zeta, s_next;
        s_next = reaching(si + h * b.v[i], h * h * k2, h * k1, FR(0), FR(0.5), FR(1), b.tangent, i, &zeta);
        a[i] = X[IO_DDQD + i] - lam * de + (s_next - si) / h;
        zeta_of[i] = zeta;
        rate[i] = h * omega * (F_ABS(si) > mu ? FR(1) : FR(-1));
        X[IO_S + i] = si;
    }
    adaptive_twisting_torque(X, &b, a, zeta_of, rate, h * FR(2) * eps, alpha_min);
    b.counter[0] += FR(1);
}

static void call_law(const real *P, const long *L, real *S, real *X)
{
    switch (FOSMC_LAW) {
    case LAW_INTEGRAL_SURFACE: integral_surface_step(P, L, S, X); break;
    case LAW_IMPLICIT_SURFACE: implicit_surface_step(P, L, S, X); break;
    case LAW_AFTFOSMC: aftfosmc_step(P, L, S, X); break;
    case LAW_IMPLICIT_AFTFOSMC: implicit_aftfosmc_step(P, L, S, X); break;
    case LAW_CTC: ctc_step(P, L, S, X); break;
    case LAW_SMC: smc_step(P, L, S, X); break;
    case LAW_NTSM: ntsm_step(P, L, S, X); break;
    case LAW_ASMC: asmc_step(P, L, S, X); break;
    case LAW_STA: sta_step(P, L, S, X); break;
    case LAW_IMPLICIT_STA: implicit_sta_step(P, L, S, X); break;
    case LAW_ASTA: asta_step(P, L, S, X); break;
    default: implicit_asta_step(P, L, S, X); break;
    }
}

/* ---- references (references:reference_eval, spline_eval) ------------------------------------- */

static void spline_eval(const real *rp, real t, real *qd, real *dqd, real *ddqd)
{
    long n = (long)rp[0], m = (long)rp[1], K = (long)rp[2], b = 3, c = 3 + m + 1, j, i, k;
    real x;
    int inside;
    if (t <= rp[b]) {
        j = 0;
        x = FR(0);
        inside = 0;
    } else if (t >= rp[b + m]) {
        j = m - 1;
        x = rp[b + m] - rp[b + m - 1];
        inside = 0;
    } else {
        long lo = 0, hi = m - 1;  /* the interval j with b_j <= t < b_j+1 */
        while (lo < hi) {
            long mid = (lo + hi + 1) / 2;
            if (rp[b + mid] <= t) lo = mid;
            else hi = mid - 1;
        }
        j = lo;
        x = t - rp[b + lo];
        inside = 1;
    }
    for (i = 0; i < n; i++) {
        real p = rp[c + j * n + i], dp = FR(0), ddp = FR(0);
        for (k = 1; k <= K; k++) {
            ddp = ddp * x + dp;
            dp = dp * x + p;
            p = p * x + rp[c + (k * m + j) * n + i];
        }
        qd[i] = p;
        dqd[i] = inside ? dp : FR(0);
        ddqd[i] = inside ? FR(2) * ddp : FR(0);
    }
}

static void reference_eval(const real *rp, real t, real *qd, real *dqd, real *ddqd)
{
    long n = (long)rp[0], i, k;
    if (FOSMC_REF_KIND == REF_EXPONENTIAL) {
        long m = (long)rp[1], off = 2, amp = 2 + n, rates = 2 + n + n * m;
        for (i = 0; i < n; i++) {
            qd[i] = rp[off + i];
            dqd[i] = FR(0);
            ddqd[i] = FR(0);
        }
        for (k = 0; k < m; k++) {
            real r = rp[rates + k], e = F_EXP(-r * t);
            for (i = 0; i < n; i++) {
                real a = rp[amp + i * m + k] * e;
                qd[i] += a;
                dqd[i] -= r * a;
                ddqd[i] += r * r * a;
            }
        }
    } else if (FOSMC_REF_KIND == REF_CONSTANT) {
        for (i = 0; i < n; i++) {
            qd[i] = rp[1 + i];
            dqd[i] = FR(0);
            ddqd[i] = FR(0);
        }
    } else if (FOSMC_REF_KIND == REF_SINUSOID) {
        for (i = 0; i < n; i++) {
            real A = rp[1 + n + i], w = rp[1 + 2 * n + i], arg = w * t + rp[1 + 3 * n + i];
            real sn = F_SIN(arg), cs = F_COS(arg);
            qd[i] = rp[1 + i] + A * sn;
            dqd[i] = A * w * cs;
            ddqd[i] = -A * w * w * sn;
        }
    } else if (FOSMC_REF_KIND == REF_SPLINE) {
        spline_eval(rp, t, qd, dqd, ddqd);
    } else {  /* quintic */
        real t0 = rp[1], dur = rp[2], tau = min2(max2((t - t0) / dur, FR(0)), FR(1));
        real inside = (t0 <= t && t <= t0 + dur) ? FR(1) : FR(0);
        real t2 = tau * tau, t3 = t2 * tau, t4 = t3 * tau, t5 = t4 * tau;
        real p = FR(10) * t3 - FR(15) * t4 + FR(6) * t5;
        real dp = (FR(30) * t2 - FR(60) * t3 + FR(30) * t4) / dur * inside;
        real ddp = (FR(60) * tau - FR(180) * t2 + FR(120) * t3) / (dur * dur) * inside;
        for (i = 0; i < n; i++) {
            real s0 = rp[3 + i], d = rp[3 + n + i] - s0;
            qd[i] = s0 + d * p;
            dqd[i] = d * dp;
            ddqd[i] = d * ddp;
        }
    }
}

/* ---- nominal models (models.two_link, models.tree_kernels) ------------------------------------ */

static void two_link_mass_bias(const real *p, const real *q, const real *dq, real *M, real *b)
{
    real c2 = F_COS(q[1]), s2 = F_SIN(q[1]), c1 = F_COS(q[0]), c12 = F_COS(q[0] + q[1]);
    real m1 = p[0], m2 = p[1], l1 = p[2], r1 = p[3], r2 = p[4], J1 = p[5], J2 = p[6], g = p[7], h;
    real m11_const = p[8] != FR(0) ? m1 * r1 * r1 + m1 * (r1 * r1 + l1 * l1) : m1 * r1 * r1 + m2 * (l1 * l1 + r2 * r2);
    M[0] = m11_const + FR(2) * m2 * l1 * r2 * c2 + J1 + J2;
    M[1] = m2 * r2 * r2 + m2 * l1 * r2 * c2 + J2;
    M[2] = M[1];
    M[3] = m2 * r2 * r2 + J2;
    h = m2 * l1 * r2 * s2;
    b[0] = -h * (FR(2) * dq[0] * dq[1] + dq[1] * dq[1]) + (m1 * r1 + m2 * l1) * g * c1 + m2 * r2 * g * c12;
    b[1] = h * dq[0] * dq[0] + m2 * r2 * g * c12;
    b[0] += p[9] * dq[0] + coulomb(p[11], dq[0], p[13]);
    b[1] += p[10] * dq[1] + coulomb(p[12], dq[1], p[14]);
}

#define SET3(a, o, x, y, z) ((a)[(o)] = (x), (a)[(o) + 1] = (y), (a)[(o) + 2] = (z))
/* r = a x b, on 3-arrays */
static inline void cross(const real *a, const real *b, real *r)
{
    real x = a[1] * b[2] - a[2] * b[1], y = a[2] * b[0] - a[0] * b[2], z = a[0] * b[1] - a[1] * b[0];
    r[0] = x;
    r[1] = y;
    r[2] = z;
}
/* r_i = sum_j A[row i + col j] x_j (in place allowed): A x with (row, col) = (3, 1), A^T x with (1, 3),
   A row-major 3x3 */
static inline void mat_strided(const real *A, int row, int col, const real *x, real *r)
{
    real a = A[0] * x[0] + A[col] * x[1] + A[2 * col] * x[2];
    real b = A[row] * x[0] + A[row + col] * x[1] + A[row + 2 * col] * x[2];
    real c = A[2 * row] * x[0] + A[2 * row + col] * x[1] + A[2 * row + 2 * col] * x[2];
    r[0] = a;
    r[1] = b;
    r[2] = c;
}
static inline void mat(const real *A, const real *x, real *r) { mat_strided(A, 3, 1, x, r); }
static inline void mat_t(const real *A, const real *x, real *r) { mat_strided(A, 1, 3, x, r); }
static inline void add3(const real *a, const real *b, real *r)
{
    r[0] = a[0] + b[0];
    r[1] = a[1] + b[1];
    r[2] = a[2] + b[2];
}

/* a force (moment n about the origin, f) on the body of w, in its parent's joint frame (_force_to_parent) */
static inline void force_to_parent(const real *wb, real *n, real *f)
{
    real t[3];
    mat(wb + TW_E, f, f);
    mat(wb + TW_E, n, n);
    cross(wb + TW_R, f, t);
    add3(n, t, n);
}

/* the body's rotation E and origin r in the parent's joint frame at joint position qk (_placement) */
static void placement(const real *pj, real qk, real *wb)
{
    const real *ax = pj + TREE_AXIS, *rot = pj + TREE_ROT;
    int i;
    if (pj[TREE_KIND] == TREE_PRISMATIC) {
        real d[3], s[3];
        for (i = 0; i < 9; i++) wb[TW_E + i] = rot[i];
        s[0] = ax[0] * qk;
        s[1] = ax[1] * qk;
        s[2] = ax[2] * qk;
        mat(rot, s, d);
        SET3(wb, TW_R, pj[TREE_POS] + d[0], pj[TREE_POS + 1] + d[1], pj[TREE_POS + 2] + d[2]);
        return;
    } else {
        real c = F_COS(qk), s = F_SIN(qk), t = FR(1) - c, x = ax[0], y = ax[1], z = ax[2];
        real j00 = c + t * x * x, j01 = t * x * y - s * z, j02 = t * x * z + s * y;
        real j10 = t * y * x + s * z, j11 = c + t * y * y, j12 = t * y * z - s * x;
        real j20 = t * z * x - s * y, j21 = t * z * y + s * x, j22 = c + t * z * z;
        for (i = 0; i < 3; i++) {
            real r0 = rot[3 * i], r1 = rot[3 * i + 1], r2 = rot[3 * i + 2];
            wb[TW_E + 3 * i] = r0 * j00 + r1 * j10 + r2 * j20;
            wb[TW_E + 3 * i + 1] = r0 * j01 + r1 * j11 + r2 * j21;
            wb[TW_E + 3 * i + 2] = r0 * j02 + r1 * j12 + r2 * j22;
        }
        for (i = 0; i < 3; i++) wb[TW_R + i] = pj[TREE_POS + i];
    }
}

/* M by the composite-rigid-body algorithm, b = C dq + G (+ friction) by RNEA (tree_mass_bias); w: n x TW_WS */
static void tree_mass_bias(const real *p, const real *q, const real *dq, real *M, real *b, real *w)
{
    const int n = FOSMC_N;
    const real mg[3] = {-p[1], -p[2], -p[3]}, zero[3] = {FR(0), FR(0), FR(0)};
    int k, i, j;
    for (k = 0; k < n; k++) {  /* forward: placements, velocities, accelerations (base: -g), body forces */
        const real *pj = p + TREE_HEAD + k * TREE_STRIDE, *ax = pj + TREE_AXIS, *hh = pj + TREE_FIRST;
        const real *op, *vp, *ap, *cp;
        real *wb = w + k * TW_WS, t[3], om[3], v[3], al[3], ac[3], su[3], tmp[3], nI[3], fI[3], nn[3], ff[3], s3[3];
        long par = (long)pj[TREE_PARENT];
        real u = dq[k], m = pj[TREE_MASS];
        placement(pj, q[k], wb);
        if (par < 0) {
            op = zero;
            vp = zero;
            ap = zero;
            cp = mg;
        } else {
            const real *wp = w + par * TW_WS;
            op = wp + TW_OM;
            vp = wp + TW_V;
            ap = wp + TW_AL;
            cp = wp + TW_AC;
        }
        cross(op, wb + TW_R, t);  /* motion transform to the body: (E^T omega, E^T (v + omega x r)) */
        mat_t(wb + TW_E, op, om);
        add3(vp, t, tmp);
        mat_t(wb + TW_E, tmp, v);
        cross(ap, wb + TW_R, t);
        mat_t(wb + TW_E, ap, al);
        add3(cp, t, tmp);
        mat_t(wb + TW_E, tmp, ac);
        su[0] = ax[0] * u;
        su[1] = ax[1] * u;
        su[2] = ax[2] * u;
        if (pj[TREE_KIND] == TREE_PRISMATIC) {  /* S dq = (0, a dq); V x (S dq) = (0, omega x a dq) */
            add3(v, su, v);
            cross(om, su, t);
            add3(ac, t, ac);
        } else {  /* S dq = (a dq, 0); V x (S dq) = (omega x a dq, v x a dq) */
            add3(om, su, om);
            cross(om, su, t);
            add3(al, t, al);
            cross(v, su, t);
            add3(ac, t, ac);
        }
        SET3(wb, TW_OM, om[0], om[1], om[2]);
        SET3(wb, TW_V, v[0], v[1], v[2]);
        SET3(wb, TW_AL, al[0], al[1], al[2]);
        SET3(wb, TW_AC, ac[0], ac[1], ac[2]);
        /* F = I A + V x* (I V), I V = (Ibar omega + h x v, m v - h x omega) */
        mat(pj + TREE_INERTIA, om, tmp);
        cross(hh, v, t);
        add3(tmp, t, nI);
        cross(hh, om, t);
        for (i = 0; i < 3; i++) fI[i] = m * v[i] - t[i];
        mat(pj + TREE_INERTIA, al, tmp);
        cross(hh, ac, t);
        add3(tmp, t, nn);
        cross(hh, al, t);
        for (i = 0; i < 3; i++) ff[i] = m * ac[i] - t[i];
        cross(om, nI, t);
        cross(v, fI, s3);
        SET3(wb, TW_N, nn[0] + t[0] + s3[0], nn[1] + t[1] + s3[1], nn[2] + t[2] + s3[2]);
        cross(om, fI, t);
        SET3(wb, TW_F, ff[0] + t[0], ff[1] + t[1], ff[2] + t[2]);
        wb[TW_CM] = m;  /* the composite inertia starts as the body's own */
        SET3(wb, TW_CH, hh[0], hh[1], hh[2]);
        for (i = 0; i < 9; i++) wb[TW_CI + i] = pj[TREE_INERTIA + i];
    }
    for (k = n - 1; k >= 0; k--) {  /* backward: joint forces into b, forces and composite inertias to the parents */
        const real *pj = p + TREE_HEAD + k * TREE_STRIDE, *ax = pj + TREE_AXIS;
        real *wb = w + k * TW_WS, *wp, nn[3], ff[3], hv[3], rv[3], m, rh, rr, along, u = dq[k];
        long par = (long)pj[TREE_PARENT];
        for (i = 0; i < 3; i++) {
            nn[i] = wb[TW_N + i];
            ff[i] = wb[TW_F + i];
        }
        along = pj[TREE_KIND] == TREE_PRISMATIC ? ax[0] * ff[0] + ax[1] * ff[1] + ax[2] * ff[2]
                                                 : ax[0] * nn[0] + ax[1] * nn[1] + ax[2] * nn[2];
        b[k] = along + pj[TREE_VISCOUS] * u + coulomb(pj[TREE_COULOMB], u, pj[TREE_SMOOTHING]);
        if (par < 0) continue;
        wp = w + par * TW_WS;
        force_to_parent(wb, nn, ff);
        SET3(wp, TW_N, wp[TW_N] + nn[0], wp[TW_N + 1] + nn[1], wp[TW_N + 2] + nn[2]);
        SET3(wp, TW_F, wp[TW_F] + ff[0], wp[TW_F + 1] + ff[1], wp[TW_F + 2] + ff[2]);
        for (i = 0; i < 3; i++) rv[i] = wb[TW_R + i];
        /* composite inertia to the parent (parallel axes), h_r = E h: h' = h_r + m r,
           Ibar' = E Ibar E^T + 2 (r.h_r) I - h_r r^T - r h_r^T + m (|r|^2 I - r r^T) */
        m = wb[TW_CM];
        mat(wb + TW_E, wb + TW_CH, hv);
        rh = rv[0] * hv[0] + rv[1] * hv[1] + rv[2] * hv[2];
        rr = rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2];
        wp[TW_CM] += m;
        SET3(wp, TW_CH, wp[TW_CH] + hv[0] + m * rv[0], wp[TW_CH + 1] + hv[1] + m * rv[1],
             wp[TW_CH + 2] + hv[2] + m * rv[2]);
        for (i = 0; i < 3; i++) {
            const real *E = wb + TW_E, *CI = wb + TW_CI;
            real e0 = E[3 * i], e1 = E[3 * i + 1], e2 = E[3 * i + 2];
            real t0 = e0 * CI[0] + e1 * CI[3] + e2 * CI[6];
            real t1 = e0 * CI[1] + e1 * CI[4] + e2 * CI[7];
            real t2 = e0 * CI[2] + e1 * CI[5] + e2 * CI[8];
            for (j = 0; j < 3; j++) {
                real acc = t0 * E[3 * j] + t1 * E[3 * j + 1] + t2 * E[3 * j + 2];
                acc += -hv[i] * rv[j] - rv[i] * hv[j] - m * rv[i] * rv[j];
                if (i == j) acc += FR(2) * rh + m * rr;
                wp[TW_CI + 3 * i + j] += acc;
            }
        }
    }
    /* M: column k is the composite inertia of k times S_k, carried to the root */
    for (k = 0; k < n * n; k++) M[k] = FR(0);
    for (k = 0; k < n; k++) {
        const real *pj = p + TREE_HEAD + k * TREE_STRIDE, *ax = pj + TREE_AXIS;
        real *wb = w + k * TW_WS, nn[3], ff[3];
        long jj = k;
        if (pj[TREE_KIND] == TREE_PRISMATIC) {  /* (h x a, m a) */
            real mk = wb[TW_CM];
            cross(wb + TW_CH, ax, nn);
            ff[0] = mk * ax[0];
            ff[1] = mk * ax[1];
            ff[2] = mk * ax[2];
            M[k * n + k] = ax[0] * ff[0] + ax[1] * ff[1] + ax[2] * ff[2] + pj[TREE_ARMATURE];
        } else {  /* (Ibar a, a x h) */
            mat(wb + TW_CI, ax, nn);
            cross(ax, wb + TW_CH, ff);
            M[k * n + k] = ax[0] * nn[0] + ax[1] * nn[1] + ax[2] * nn[2] + pj[TREE_ARMATURE];
        }
        for (;;) {
            const real *pp;
            long par = (long)p[TREE_HEAD + jj * TREE_STRIDE + TREE_PARENT];
            real val;
            if (par < 0) break;
            force_to_parent(w + jj * TW_WS, nn, ff);
            jj = par;
            pp = p + TREE_HEAD + jj * TREE_STRIDE;
            val = pp[TREE_KIND] == TREE_PRISMATIC
                      ? pp[TREE_AXIS] * ff[0] + pp[TREE_AXIS + 1] * ff[1] + pp[TREE_AXIS + 2] * ff[2]
                      : pp[TREE_AXIS] * nn[0] + pp[TREE_AXIS + 1] * nn[1] + pp[TREE_AXIS + 2] * nn[2];
            M[k * n + jj] = val;
            M[jj * n + k] = val;
        }
    }
}

/* ---- the estimator (engines.estimate) ---------------------------------------------------------- */

static void difference(int first, real z, real h, real alpha, real *x, int i)
{
    const int n = FOSMC_N;
    if (first) x[i + n] = FR(0);  /* the sensor starts at rest */
    else x[i + n] = x[i + n] + alpha * ((z - x[i]) / h - x[i + n]);
    x[i] = z;
}

/* one prediction-update of joint i's filter, m = 2 (q, dq) or 3 (q, dq, w); Pc its 3 x 3 covariance (_kalman) */
static void kalman(int first, real z, real z_dq, real a, real h, real r, real qa, real qw, int m, real *x, int i,
                   real *Pc)
{
    const int n = FOSMC_N;
    real hh, w, acc, f01, f02, f12, a00, a01, a02, a11, a12, s, k0, k1, k2, innovation, p0, p1, p2;
    if (first) {
        int j;
        x[i] = z;
        x[i + n] = z_dq;
        x[i + 2 * n] = FR(0);
        for (j = 0; j < 9; j++) Pc[j] = FR(0);
        Pc[0] = max2(r, FR(INITIAL_Q_VARIANCE_FLOOR));
        Pc[4] = FR(INITIAL_DQ_VARIANCE);
        Pc[8] = m == 3 ? FR(INITIAL_W_VARIANCE) : FR(0);
        return;
    }
    hh = FR(0.5) * h * h;
    w = m == 3 ? x[i + 2 * n] : FR(0);
    acc = a + w;
    x[i] = x[i] + h * x[i + n] + hh * acc;
    x[i + n] = x[i + n] + h * acc;
    f01 = h;
    f02 = m == 3 ? hh : FR(0);
    f12 = m == 3 ? h : FR(0);
    a00 = Pc[0] + f01 * Pc[3] + f02 * Pc[6];
    a01 = Pc[1] + f01 * Pc[4] + f02 * Pc[7];
    a02 = Pc[2] + f01 * Pc[5] + f02 * Pc[8];
    a11 = Pc[4] + f12 * Pc[7];
    a12 = Pc[5] + f12 * Pc[8];
    Pc[0] = a00 + a01 * f01 + a02 * f02 + qa * hh * hh;
    Pc[1] = a01 + a02 * f12 + qa * hh * h;
    Pc[2] = a02;
    Pc[4] = a11 + a12 * f12 + qa * h * h;
    Pc[5] = a12;
    Pc[8] = Pc[8] + (m == 3 ? qw * h * h : FR(0));
    Pc[3] = Pc[1];
    Pc[6] = Pc[2];
    Pc[7] = Pc[5];
    s = Pc[0] + r;
    if (!(s > FR(0))) return;
    k0 = Pc[0] / s;
    k1 = Pc[1] / s;
    k2 = Pc[2] / s;
    innovation = z - x[i];
    x[i] = x[i] + k0 * innovation;
    x[i + n] = x[i + n] + k1 * innovation;
    if (m == 3) x[i + 2 * n] = x[i + 2 * n] + k2 * innovation;
    p0 = Pc[0];
    p1 = Pc[1];
    p2 = Pc[2];
    Pc[0] = p0 - k0 * p0;
    Pc[1] = p1 - k0 * p1;
    Pc[2] = p2 - k0 * p2;
    Pc[4] = Pc[4] - k1 * p1;
    Pc[5] = Pc[5] - k1 * p2;
    Pc[8] = Pc[8] - k2 * p2;
    Pc[3] = Pc[1];
    Pc[6] = Pc[2];
    Pc[7] = Pc[5];
}

/* Levant's second-order differentiator of the measured q, one Euler step (_levant) */
static void levant(int first, real z, real z_dq, real h, real lipschitz, real *x, int i)
{
    const int n = FOSMC_N;
    real e, v0, d1, v1, v2;
    if (first) {
        x[i] = z;
        x[i + n] = z_dq;
        x[i + 2 * n] = FR(0);
        return;
    }
    e = x[i] - z;
    v0 = -FR(LEVANT_L0) * F_POW(lipschitz, FR(1.0 / 3.0)) * F_POW(F_ABS(e), FR(2.0 / 3.0)) * sign0(e) + x[i + n];
    d1 = x[i + n] - v0;
    v1 = -FR(LEVANT_L1) * F_SQRT(lipschitz) * F_SQRT(F_ABS(d1)) * sign0(d1) + x[i + 2 * n];
    v2 = -FR(LEVANT_L2) * lipschitz * sign0(x[i + 2 * n] - v1);
    x[i] = x[i] + h * v0;
    x[i + n] = x[i + n] + h * v1;
    x[i + 2 * n] = x[i + 2 * n] + h * v2;
}

/* the estimate in place of the measurement in X at sample kg (estimate) */
static void estimate(long kg, real *X, const real *lp, real *ls)
{
    const int n = FOSMC_N;
    long kind = (long)lp[LP_ESTIMATOR], d = FOSMC_DELAY, tm = kg - d > 0 ? kg - d : 0, j;
    real h = lp[LP_PERIOD], hh = FR(0.5) * h * h, *x = ls + LS_X_HAT;
    int first = kg == 0, predict = lp[LP_PREDICT] != FR(0) && kg > tm, i;
    if (first || kg > d) {  /* a new measurement (for kg = 1 .. d the sensor repeats sample 0's) */
        long acc = LS_LINE + ((tm - 1 + (d + 1)) % (d + 1)) * LINE_ENTRY * n + 2 * n;
        for (i = 0; i < n; i++) {
            real z = X[IO_Q + i], z_dq = X[IO_DQ + i];
            if (kind == EST_DIFFERENCE) difference(first, z, h, lp[LP_ALPHA], x, i);
            else if (kind == EST_KALMAN || kind == EST_ESO)
                kalman(first, z, z_dq, first ? FR(0) : ls[acc + i], h, lp[LP_JOINTS + n + i], lp[LP_QA], lp[LP_QW],
                       kind == EST_ESO ? 3 : 2, x, i, ls + LS_COV + 9 * i);
            else if (kind == EST_LEVANT) levant(first, z, z_dq, h, lp[LP_LIPSCHITZ], x, i);
        }
    }
    for (i = 0; i < n; i++) {
        real q = x[i], v = x[i + n];
        if (predict) {  /* carried over the delay: the accelerations applied at tm .. kg - 1 */
            real w = kind == EST_ESO ? x[i + 2 * n] : FR(0);
            for (j = tm; j < kg; j++) {
                real a = ls[LS_LINE + (j % (d + 1)) * LINE_ENTRY * n + 2 * n + i] + w;
                q = q + h * v + hh * a;
                v = v + h * a;
            }
        }
        X[IO_Q + i] = q;
        X[IO_DQ + i] = v;
    }
}

/* solve A x = r, A symmetric positive definite (overwritten by its Cholesky factor) (cholesky_solve) */
static void cholesky_solve(real *A, const real *r, real *out)
{
    const int n = FOSMC_N;
    int i, j, m;
    for (j = 0; j < n; j++) {
        real d = A[j * n + j];
        for (m = 0; m < j; m++) d -= A[j * n + m] * A[j * n + m];
        A[j * n + j] = F_SQRT(d);
        for (i = j + 1; i < n; i++) {
            real v = A[i * n + j];
            for (m = 0; m < j; m++) v -= A[i * n + m] * A[j * n + m];
            A[i * n + j] = v / A[j * n + j];
        }
    }
    for (i = 0; i < n; i++) {
        real v = r[i];
        for (m = 0; m < i; m++) v -= A[i * n + m] * out[m];
        out[i] = v / A[i * n + i];
    }
    for (i = n - 1; i >= 0; i--) {
        real v = out[i];
        for (m = i + 1; m < n; m++) v -= A[m * n + i] * out[m];
        out[i] = v / A[i * n + i];
    }
}

/* the nominal acceleration M0^-1 (tau - b0) into the delay line's entry kg (record_acceleration) */
static void record_acceleration(long kg, const real *tau, const real *X, real *ls)
{
    const int n = FOSMC_N;
    long d = FOSMC_DELAY;
    int i;
    for (i = 0; i < n * n; i++) ls[LS_WORK_M + i] = X[IO_M0 + i];
    for (i = 0; i < n; i++) ls[LS_WORK_R + i] = tau[i] - X[IO_B0 + i];
    cholesky_solve(ls + LS_WORK_M, ls + LS_WORK_R, ls + LS_LINE + (kg % (d + 1)) * LINE_ENTRY * n + 2 * n);
}

/* ---- the loop step (realtime: rt_measure, rt_control; engines.step: saturate) ------------------ */

size_t fosmc_state_size(void) { return sizeof(fosmc_state); }

void fosmc_init(fosmc_state *s)
{
    memset(s, 0, sizeof *s);
    memcpy(s->S, fosmc_params_S0, sizeof s->S);
}

static int step(fosmc_state *s, fosmc_real t, const fosmc_real *q, const fosmc_real *dq, const fosmc_real *qd,
                const fosmc_real *dqd, const fosmc_real *ddqd, fosmc_real *tau)
{
    const real *lp = fosmc_params_lp, *limit = fosmc_params_limit;
    real *X = s->X, *ls = s->ls, rate_h = lp[LP_RATE];
    long kg = s->steps;
    int i, finite = 1;
    if (dq == NULL && lp[LP_ESTIMATOR] == FR(0)) {
        for (i = 0; i < FOSMC_N; i++) tau[i] = FR(0);
        return FOSMC_NO_VELOCITY;
    }
    for (i = 0; i < FOSMC_N; i++) {
        X[IO_Q + i] = q[i];
        X[IO_DQ + i] = dq == NULL ? FR(0) : dq[i];
    }
    if (lp[LP_ESTIMATOR] != FR(0)) estimate(kg, X, lp, ls);
    if (qd == NULL) reference_eval(fosmc_params_R, t, X + IO_QD, X + IO_DQD, X + IO_DDQD);
    else
        for (i = 0; i < FOSMC_N; i++) {
            X[IO_QD + i] = qd[i];
            X[IO_DQD + i] = dqd[i];
            X[IO_DDQD + i] = ddqd[i];
        }
    if (FOSMC_NOMINAL == NOMINAL_TWO_LINK) two_link_mass_bias(fosmc_params_nominal, X + IO_Q, X + IO_DQ, X + IO_M0, X + IO_B0);
    else tree_mass_bias(fosmc_params_nominal, X + IO_Q, X + IO_DQ, X + IO_M0, X + IO_B0, s->tree_work);
    call_law(fosmc_params_P, fosmc_params_L, s->S, X);
    for (i = 0; i < FOSMC_N; i++) {  /* the actuator's box: the torque limit and the rate around the last torque */
        real x = X[IO_TAU + i], lo = -limit[i], hi = limit[i], *prev = ls + LS_TAU_PREV + i;
        s->tau_cmd[i] = x;
        if (rate_h < F_INF) {
            lo = max2(lo, *prev - rate_h);
            hi = min2(hi, *prev + rate_h);
        }
        tau[i] = x > hi ? hi : (x < lo ? lo : x);
        *prev = tau[i];
        if (!isfinite(x) || !isfinite(X[IO_S + i])) finite = 0;
    }
    if (lp[LP_USES_MODEL] != FR(0)) record_acceleration(kg, tau, X, ls);
    s->steps = kg + 1;
    if (s->steps >= FOSMC_STEPS_WRAP) s->steps -= FOSMC_STEPS_WRAP / 2 / (FOSMC_DELAY + 1) * (FOSMC_DELAY + 1);
    return finite ? FOSMC_OK : FOSMC_NOT_FINITE;
}

int fosmc_step(fosmc_state *s, fosmc_real t, const fosmc_real q[FOSMC_N], const fosmc_real *dq,
               fosmc_real tau[FOSMC_N])
{
    return step(s, t, q, dq, NULL, NULL, NULL, tau);
}

int fosmc_step_ref(fosmc_state *s, fosmc_real t, const fosmc_real q[FOSMC_N], const fosmc_real *dq,
                   const fosmc_real qd[FOSMC_N], const fosmc_real dqd[FOSMC_N], const fosmc_real ddqd[FOSMC_N],
                   fosmc_real tau[FOSMC_N])
{
    return step(s, t, q, dq, qd, dqd, ddqd, tau);
}

const fosmc_real *fosmc_q_hat(const fosmc_state *s) { return s->X + IO_Q; }
const fosmc_real *fosmc_dq_hat(const fosmc_state *s) { return s->X + IO_DQ; }
const fosmc_real *fosmc_qd(const fosmc_state *s) { return s->X + IO_QD; }
const fosmc_real *fosmc_sliding(const fosmc_state *s) { return s->X + IO_S; }
const fosmc_real *fosmc_xi(const fosmc_state *s) { return s->X + IO_XI; }
