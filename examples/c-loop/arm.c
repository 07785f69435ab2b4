/* The plant of the example: M(q) q'' + C(q, q') q' + G(q) = tau + tau_d, the paper's arm (fosmc.models.two_link). */
#include <math.h>

#include "arm.h"

static const double m1 = 0.5, m2 = 1.5, l1 = 1.0, r1 = 0.5, r2 = 0.85, J1 = 5.0, J2 = 5.0, g = 9.8;

/* q'' at (q, v) under u = tau + tau_d */
static void accel(const double q[2], const double v[2], const double u[2], double a[2])
{
    double c2 = cos(q[1]), s2 = sin(q[1]), c1 = cos(q[0]), c12 = cos(q[0] + q[1]);
    double M00 = m1 * r1 * r1 + m2 * (l1 * l1 + r2 * r2) + 2.0 * m2 * l1 * r2 * c2 + J1 + J2;
    double M01 = m2 * r2 * r2 + m2 * l1 * r2 * c2 + J2, M11 = m2 * r2 * r2 + J2;
    double h = m2 * l1 * r2 * s2, g12 = m2 * r2 * g * c12;
    double b0 = -h * (2.0 * v[0] * v[1] + v[1] * v[1]) + (m1 * r1 + m2 * l1) * g * c1 + g12;
    double b1 = h * v[0] * v[0] + g12;
    double r0 = u[0] - b0, r1_ = u[1] - b1, det = M00 * M11 - M01 * M01;
    a[0] = (M11 * r0 - M01 * r1_) / det;
    a[1] = (M00 * r1_ - M01 * r0) / det;
}

/* Section 5: tau_d = [0.2 sin t + 0.5 sin 10t, 0.2 cos 2t + 0.5 sin 10t] N m */
static void input(const double tau[2], double t, double u[2])
{
    u[0] = tau[0] + 0.2 * sin(t) + 0.5 * sin(10.0 * t);
    u[1] = tau[1] + 0.2 * cos(2.0 * t) + 0.5 * sin(10.0 * t);
}

void arm_rk4(arm_state *x, const double tau[2], double t, double h)
{
    double u[2], q2[2], v2[2], q3[2], v3[2], q4[2], v4[2], a1[2], a2[2], a3[2], a4[2];
    int i;
    input(tau, t, u);
    accel(x->q, x->dq, u, a1);
    input(tau, t + 0.5 * h, u);
    for (i = 0; i < 2; i++) {
        q2[i] = x->q[i] + 0.5 * h * x->dq[i];
        v2[i] = x->dq[i] + 0.5 * h * a1[i];
    }
    accel(q2, v2, u, a2);
    for (i = 0; i < 2; i++) {
        q3[i] = x->q[i] + 0.5 * h * v2[i];
        v3[i] = x->dq[i] + 0.5 * h * a2[i];
    }
    accel(q3, v3, u, a3);
    input(tau, t + h, u);
    for (i = 0; i < 2; i++) {
        q4[i] = x->q[i] + h * v3[i];
        v4[i] = x->dq[i] + h * a3[i];
    }
    accel(q4, v4, u, a4);
    for (i = 0; i < 2; i++) {
        x->q[i] += h / 6.0 * (x->dq[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
        x->dq[i] += h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
    }
}
