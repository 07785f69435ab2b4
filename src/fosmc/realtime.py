"""A controller for real-time loops: ``tau = rt.step(t, q, dq)``, one compiled call per sample.

All parameters sit in one float vector and all working data in one float vector, so a call
crosses from Python into compiled code with seven arguments and allocates no arrays: the
returned torque is an internal buffer that the next call overwrites (copy it to keep it).
Call ``step`` once per control period ``dt`` (the fractional memory assumes a uniform grid);
``t`` sets the reference sample. ``save()``/``restore()`` snapshot the state, ``reset()``
returns to t = 0. Needs a compiled reference. With the two-link arm as nominal model the whole
step is compiled; any other nominal model (Pinocchio, MuJoCo, n joints) is evaluated from Python
into the state vector first, and the rest of the step is the same compiled call.

>>> from fosmc.config import load_config
>>> from fosmc.runner import build_scenario
>>> sc = build_scenario(load_config("paper"))
>>> rt = RealTimeController(sc.controller, sc.reference)
>>> tau = rt.step(0.0, np.array([0.5, 2.0]), np.zeros(2))
"""

from __future__ import annotations

import numpy as np
from ._jit import kernel

from .controllers.kernels import WORK_ROWS, control_step
from .errors import ShapeError
from .models.two_link import TwoLinkArm, two_link_mass_bias
from .references import reference_eval

# L layout: scalar codes, then segment bounds into P and S
_LAW, _ADAPT, _SW, _CAP, _CODE, _N, _FSZ, _REF, _FROWS_C, _NOMINAL_GIVEN = range(10)
_P_SEGS = ("g", "eta", "fp", "pnom", "rp")
_S_SEGS = ("frac", "frac_c", "z", "g_prev", "xi", "x0", "counter", "work", "M0", "b0", "qd", "dqd", "ddqd", "s", "e2", "xi_out")
_P0 = 10
_S0 = _P0 + 2 * len(_P_SEGS)


@kernel
def rt_step(P, L, S, t, q, dq, tau):
    n, fsz = L[_N], L[_FSZ]
    g = P[L[_P0] : L[_P0 + 1]]
    eta = P[L[_P0 + 2] : L[_P0 + 3]]
    fp = P[L[_P0 + 4] : L[_P0 + 5]]
    pnom = P[L[_P0 + 6] : L[_P0 + 7]]
    rp = P[L[_P0 + 8] : L[_P0 + 9]]
    b = _S0
    frac = S[L[b] : L[b + 1]].reshape((n, fsz))
    frac_c = S[L[b + 2] : L[b + 3]].reshape((L[_FROWS_C], fsz))
    z = S[L[b + 4] : L[b + 5]].reshape((2, n))
    g_prev = S[L[b + 6] : L[b + 7]].reshape((2, n))
    xi = S[L[b + 8] : L[b + 9]]
    x0 = S[L[b + 10] : L[b + 11]]
    counter = S[L[b + 12] : L[b + 13]]
    work = S[L[b + 14] : L[b + 15]].reshape((WORK_ROWS, n))
    M0 = S[L[b + 16] : L[b + 17]].reshape((n, n))
    b0 = S[L[b + 18] : L[b + 19]]
    qd = S[L[b + 20] : L[b + 21]]
    dqd = S[L[b + 22] : L[b + 23]]
    ddqd = S[L[b + 24] : L[b + 25]]
    s_out = S[L[b + 26] : L[b + 27]]
    e2_out = S[L[b + 28] : L[b + 29]]
    xi_out = S[L[b + 30] : L[b + 31]]
    reference_eval(L[_REF], rp, t, qd, dqd, ddqd)
    if L[_NOMINAL_GIVEN] == 0:
        two_link_mass_bias(pnom, q, dq, M0, b0)
    control_step(L[_LAW], g, eta, L[_ADAPT] != 0, L[_SW], P[0], P[1], L[_CAP] != 0, L[_CODE], fp, frac, frac_c,
                 z, g_prev, xi, x0, counter, work, q, dq, qd, dqd, ddqd, M0, b0, tau, s_out, e2_out, xi_out)


def _concat(parts: dict[str, np.ndarray], start: int) -> tuple[np.ndarray, list[int]]:
    bounds, pos = [], start
    for arr in parts.values():
        bounds += [pos, pos + arr.size]
        pos += arr.size
    return np.concatenate([np.ravel(a).astype(float) for a in parts.values()]), bounds


class RealTimeController:
    """Allocation-free ``step(t, q, dq) -> tau`` around an existing controller and reference."""

    def __init__(self, controller, reference):
        compiled_nominal = isinstance(controller.nominal, TwoLinkArm)
        if not hasattr(reference, "packed"):
            raise TypeError(f"RealTimeController needs a compiled reference; {type(reference).__name__} has none")
        law, g, eta, adaptive, sw_code, width, dt, caputo, code, fp = controller.kernel_args()
        ref_kind, rp = reference.packed()
        n = controller.n
        st = controller.init_state()
        pnom = controller.nominal.packed if compiled_nominal else np.zeros(1)
        P_parts = {"g": g, "eta": eta, "fp": fp, "pnom": pnom, "rp": rp}
        P_body, p_bounds = _concat(P_parts, 2)
        self._P = np.concatenate([[width, dt], P_body])
        zeros = np.zeros(n)
        S_parts = {"frac": st.frac, "frac_c": st.frac_caputo, "z": st.z, "g_prev": st.g_prev, "xi": st.xi,
                   "x0": st.x0, "counter": st.counter, "work": st.work, "M0": st.M0, "b0": st.b0, "qd": zeros,
                   "dqd": zeros, "ddqd": zeros, "s": zeros, "e2": zeros, "xi_out": np.zeros(3)}
        self._S, s_bounds = _concat(S_parts, 0)
        self._S0 = self._S.copy()
        header = [law, int(adaptive), sw_code, int(caputo), code, n, st.frac.shape[1], ref_kind, st.frac_caputo.shape[0],
                  int(not compiled_nominal)]
        self._L = np.array(header + p_bounds + s_bounds, dtype=np.int64)
        self._seg = {name: (s_bounds[2 * i], s_bounds[2 * i + 1]) for i, name in enumerate(_S_SEGS)}
        self._tau = np.zeros(n)
        self._nominal = None if compiled_nominal else controller.nominal
        self._M0 = self._view("M0").reshape(n, n)
        self._b0 = self._view("b0")
        self._shape = (n,)
        self.n = n
        self.dt = dt

    def step(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Torque at time t for the measured (q, dq) (float64 arrays of shape (n,)); buffer reused."""
        # the compiled step does no bounds checks, so shapes are checked here (about 0.1 us)
        if q.shape != self._shape or dq.shape != self._shape:
            raise ShapeError(f"q and dq must have shape {self._shape}, got {q.shape} and {dq.shape}")
        if self._nominal is not None:
            self._nominal.mass_and_bias(q, dq, self._M0, self._b0)
        rt_step(self._P, self._L, self._S, t, q, dq, self._tau)
        return self._tau

    def _view(self, name: str) -> np.ndarray:
        a, b = self._seg[name]
        return self._S[a:b]

    @property
    def s(self) -> np.ndarray:
        return self._view("s").copy()

    @property
    def xi(self) -> np.ndarray:
        """Adaptive estimates used by the last step."""
        return self._view("xi_out").copy()

    @property
    def steps(self) -> int:
        return int(self._view("counter")[0])

    def reset(self) -> None:
        self._S[:] = self._S0

    def save(self) -> np.ndarray:
        return self._S.copy()

    def restore(self, snapshot: np.ndarray) -> None:
        if snapshot.shape != self._S.shape:
            raise ValueError(f"snapshot must have shape {self._S.shape}, got {snapshot.shape}")
        self._S[:] = snapshot
