/* The exported controller in a real-time loop: once per period FOSMC_CONTROL_DT (clock_nanosleep to an
 * absolute deadline, SCHED_FIFO when permitted), read the sensor, call fosmc_step, apply the torque to a
 * C model of the paper arm (arm.c, integrated in 10 substeps per period). The sensor is the `hardware`
 * config's: q only, one period old (FOSMC_DELAY), rounded to a 16-bit encoder's step; dq = NULL lets the
 * exported estimator make it. Prints the worst time of fosmc_step, the missed periods and the tracking
 * error. Usage: ./c-loop [SECONDS]   (default 10) */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "arm.h"
#include "fosmc_controller.h"

#define SUBSTEPS 10
#define ENCODER_STEP (6.283185307179586 / 65536.0) /* 2 pi / 2^16 */
#define HISTORY (FOSMC_DELAY + 1)

static double seconds_between(const struct timespec *a, const struct timespec *b)
{
    return (double)(b->tv_sec - a->tv_sec) + 1e-9 * (double)(b->tv_nsec - a->tv_nsec);
}

static void advance(struct timespec *t, long ns)
{
    t->tv_nsec += ns;
    while (t->tv_nsec >= 1000000000L) {
        t->tv_nsec -= 1000000000L;
        t->tv_sec += 1;
    }
}

int main(int argc, char **argv)
{
    const double h = FOSMC_CONTROL_DT, t_final = argc > 1 ? atof(argv[1]) : 10.0;
    const long steps = (long)(t_final / h + 0.5), period_ns = (long)(h * 1e9 + 0.5);
    const double settled = t_final >= 10.0 ? 5.0 : 0.5 * t_final; /* the error is reported from here on */
    static fosmc_state s; /* the controller's whole state (static: off the stack) */
    struct sched_param sp;
    struct timespec next, a, b;
    arm_state x = {{0.5, 2.0}, {0.0, 0.0}}; /* the config's initial state */
    double history[HISTORY][2], worst = 0.0, total = 0.0, max_e[2] = {0.0, 0.0}, max_tau = 0.0;
    long k, missed = 0;
    int i, fifo;

    memset(&sp, 0, sizeof sp);
    sp.sched_priority = sched_get_priority_min(SCHED_FIFO) + 10;
    fifo = sched_setscheduler(0, SCHED_FIFO, &sp) == 0;
    printf("fosmc c-loop: %d joints, period %g s, %ld steps (%g s), %s\n", FOSMC_N, h, steps, t_final,
           fifo ? "SCHED_FIFO" : "normal scheduling (SCHED_FIFO not permitted)");
    if (FOSMC_N != 2) {
        fprintf(stderr, "this example's plant is the paper's two-link arm; export a two-joint config\n");
        return 2;
    }
    for (k = 0; k < HISTORY; k++) memcpy(history[k], x.q, sizeof x.q);
    fosmc_init(&s);
    clock_gettime(CLOCK_MONOTONIC, &next);
    for (k = 0; k < steps; k++) {
        double t = (double)k * h, tau_d[2];
        fosmc_real z[2], dz[2], tau[2];
        const double *seen = history[(k - FOSMC_DELAY + HISTORY * (FOSMC_DELAY + 1)) % HISTORY];
        const fosmc_real *qd;
        int status;
        if (k < FOSMC_DELAY) seen = history[0];
        for (i = 0; i < 2; i++) { /* the sensor: q, FOSMC_DELAY periods old, on the encoder's grid */
            z[i] = (fosmc_real)(ENCODER_STEP * floor(seen[i] / ENCODER_STEP + 0.5));
            dz[i] = (fosmc_real)x.dq[i];
        }
        clock_gettime(CLOCK_MONOTONIC, &a);
        status = fosmc_step(&s, (fosmc_real)t, z, FOSMC_ESTIMATOR != 0 ? NULL : dz, tau);
        clock_gettime(CLOCK_MONOTONIC, &b);
        if (status != FOSMC_OK) {
            fprintf(stderr, "fosmc_step returned %d at t = %g s: stopping\n", status, t);
            return 1;
        }
        total += seconds_between(&a, &b);
        if (seconds_between(&a, &b) > worst) worst = seconds_between(&a, &b);
        qd = fosmc_qd(&s);
        for (i = 0; i < 2; i++) {
            if (t >= settled && fabs(x.q[i] - (double)qd[i]) > max_e[i]) max_e[i] = fabs(x.q[i] - (double)qd[i]);
            if (fabs((double)tau[i]) > max_tau) max_tau = fabs((double)tau[i]);
            tau_d[i] = (double)tau[i];
        }
        for (i = 0; i < SUBSTEPS; i++) arm_rk4(&x, tau_d, t + i * h / SUBSTEPS, h / SUBSTEPS);
        memcpy(history[(k + 1) % HISTORY], x.q, sizeof x.q);
        advance(&next, period_ns); /* the next deadline; a step that ends after it is a missed period */
        clock_gettime(CLOCK_MONOTONIC, &a);
        if (seconds_between(&next, &a) > 0.0) missed++;
        else
            while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL) == EINTR) {
            }
    }
    printf("fosmc_step: worst %.2f us, mean %.2f us; missed periods: %ld of %ld\n", worst * 1e6, total / steps * 1e6,
           missed, steps);
    printf("max |e| for t >= %g s: %.3g rad, %.3g rad; max |tau| %.1f N m\n", settled, max_e[0], max_e[1], max_tau);
    return 0;
}
