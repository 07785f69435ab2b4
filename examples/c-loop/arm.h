/* The paper's two-link arm as the plant of the example loop (fosmc's `hardware` config: Table 2 with
 * the true masses m = (0.5, 1.5), the Section 5 disturbance), integrated by classical RK4. */
#ifndef ARM_H
#define ARM_H

typedef struct {
    double q[2], dq[2];
} arm_state;

/* one RK4 step of length h from time t with the torque tau held (the disturbance of Section 5 added) */
void arm_rk4(arm_state *x, const double tau[2], double t, double h);

#endif
