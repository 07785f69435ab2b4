"""Independent numpy implementations of the estimators of fosmc.estimator, written in matrix
form (the kernels work joint by joint, element by element), for the tests to compare whole
runs against.

Each takes the sensor's output z (K, n) (what the law would read without an estimator), the
model's acceleration a (K, n) recorded after the actuator at each sample (a[k] from the torque
applied at sample k), the control period h and the delay d, and returns the estimate (q, dq)
the law reads at every sample.
"""

import numpy as np

LEVANT = (3.0, 1.5, 1.1)


def _carry(q, dq, w, a, k, tm, h):
    """The estimate of time tm carried to time k with the accelerations a[tm .. k - 1] (+ w)."""
    for j in range(tm, k):
        q, dq = q + h * dq + 0.5 * h * h * (a[j] + w), dq + h * (a[j] + w)
    return q, dq


def run_filter(z, a, h, d, predict, first, update, carry_w=False):
    """The timing shared by every kind: a new measurement at k = 0 and k > d (of time k - d),
    the estimate of that time, carried forward over the delay when ``predict`` (with the
    disturbance estimate state[2] added to the acceleration when ``carry_w``)."""
    K, n = z.shape
    out_q, out_dq = np.empty((K, n)), np.empty((K, n))
    state = None
    for k in range(K):
        tm = max(k - d, 0)
        if k == 0:
            state = first(z[0])
        elif k > d:
            state = update(state, z[k], a[tm - 1])
        q, dq, w = state[0], state[1], (state[2] if carry_w else 0.0)
        if predict:
            q, dq = _carry(q, dq, w, a, k, tm, h)
        out_q[k], out_dq[k] = q, dq
    return out_q, out_dq


def difference(z, a, h, d, alpha, predict=False):
    def first(z0):
        return (z0.copy(), np.zeros_like(z0), np.zeros_like(z0))

    def update(s, zk, _a):
        return (zk.copy(), s[1] + alpha * ((zk - s[0]) / h - s[1]), s[2])

    return run_filter(z, a, h, d, predict, first, update)


def kalman(z, a, h, d, r, accel_noise, disturbance_noise=None, predict=False, dq0=None):
    """The Kalman filter (disturbance_noise None) or the extended-state observer, one filter
    per joint, P0 = diag(max(r, 1e-12), 1, 100); r one variance or one per joint."""
    m = 2 if disturbance_noise is None else 3
    n = z.shape[1]
    r = np.broadcast_to(np.asarray(r, dtype=float), (n,))
    F = np.array([[1.0, h, h * h / 2], [0.0, 1.0, h], [0.0, 0.0, 1.0]])[:m, :m]
    B = np.array([h * h / 2, h, 0.0])[:m]
    G = B.copy()
    Q = accel_noise ** 2 * np.outer(G, G)
    if m == 3:
        Q[2, 2] += (disturbance_noise * h) ** 2
    H = np.zeros((1, m))
    H[0, 0] = 1.0
    dq0 = np.zeros(n) if dq0 is None else dq0

    def first(z0):
        x = np.zeros((n, m))
        x[:, 0], x[:, 1] = z0, dq0
        P = np.array([np.diag([max(r[i], 1e-12), 1.0, 100.0][:m]) for i in range(n)])
        return _pack(x, P, m)

    def update(s, zk, ak):
        x, P = s[3], s[4]
        xn, Pn = np.empty_like(x), np.empty_like(P)
        for i in range(n):
            xp = F @ x[i] + B * ak[i]  # w (m = 3) enters like the input acceleration
            Pp = F @ P[i] @ F.T + Q
            S = (H @ Pp @ H.T)[0, 0] + r[i]
            K = (Pp @ H.T)[:, 0] / S
            xn[i] = xp + K * (zk[i] - xp[0])
            Pn[i] = (np.eye(m) - np.outer(K, H[0])) @ Pp
        return _pack(xn, Pn, m)

    return run_filter(z, a, h, d, predict, first, update, carry_w=m == 3)


def _pack(x, P, m):
    w = x[:, 2] if m == 3 else np.zeros(x.shape[0])
    return (x[:, 0], x[:, 1], w, x, P)


def levant(z, a, h, d, lipschitz, predict=False, dq0=None):
    n = z.shape[1]
    l0, l1, l2 = LEVANT
    L = lipschitz
    dq0 = np.zeros(n) if dq0 is None else dq0

    def first(z0):
        return (z0.copy(), dq0.copy(), np.zeros(n))

    def update(s, zk, _a):
        z0, z1, z2 = s[0], s[1], s[2]
        e = z0 - zk
        v0 = -l0 * np.cbrt(L) * np.abs(e) ** (2 / 3) * np.sign(e) + z1
        v1 = -l1 * np.sqrt(L) * np.sqrt(np.abs(z1 - v0)) * np.sign(z1 - v0) + z2
        v2 = -l2 * L * np.sign(z2 - v1)
        return (z0 + h * v0, z1 + h * v1, z2 + h * v2)

    return run_filter(z, a, h, d, predict, first, update)


def sensor_output(q, d, resolution):
    """What the sensor gives at every sample: q of sample k - d (sample 0 before that), rounded
    to the encoder step (one value or one per joint; 0: none)."""
    idx = np.maximum(np.arange(q.shape[0]) - d, 0)
    x = q[idx]
    res = np.broadcast_to(np.asarray(resolution, dtype=float), (q.shape[1],))
    out = x.copy()
    for i in np.flatnonzero(res > 0):
        out[:, i] = res[i] * np.floor(x[:, i] / res[i] + 0.5)
    return out


def model_acceleration(nominal, q_hat, dq_hat, tau):
    """a[k] = M0(q_hat[k])^-1 (tau[k] - b0(q_hat[k], dq_hat[k])) with numpy's solver."""
    K, n = tau.shape
    a = np.empty((K, n))
    M, b = np.empty((n, n)), np.empty(n)
    for k in range(K):
        nominal.mass_and_bias(q_hat[k], dq_hat[k], M, b)
        a[k] = np.linalg.solve(M, tau[k] - b)
    return a
