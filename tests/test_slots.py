"""Named slots of the packed vectors: offsets, packing and the compiled readers agree."""

import dataclasses

import numpy as np
import pytest

from numba import njit

from fosmc._jit import at
from fosmc.controllers.blocks import coriolis_matrix, io
from fosmc.controllers.implicit import IMPLICIT_PARAMS, Discretization
from fosmc.controllers.integral_surface import AblationGains, FixedTimeGains, SurfaceGains, SurfaceSlot
from fosmc.controllers.layout import IO, IO_AT
from fosmc.engines.bundles import LOOP_STATE, LP_JOINTS, LoopParam
from fosmc.estimator import EstimatorSpec
from fosmc.scenario import ActuatorSpec, RunSpec, SensorSpec
from fosmc.slots import N, N2, REST, Slot, VectorLayout, field_slots, fixed, pack_as, pack_fields


def test_offsets_are_the_sums_of_the_sizes_before_them():
    lay = VectorLayout("demo", (Slot("a", N), Slot("M", N2, cols="n"), Slot("b", fixed(3)), Slot("c", N)))
    for n in (1, 2, 7):
        assert [lay.offset(s, n) for s in lay.names] == [0, n, n + n * n, n + n * n + 3]
        assert lay.size(n) == 2 * n + n * n + 3
        assert [at(c, n) for c in lay.at] == [lay.offset(s, n) for s in lay.names]


def test_the_io_vector_is_the_one_the_kernels_were_written_for():
    # the hand-written offsets this layout replaced, for every joint count the tests use
    for n in range(1, 10):
        expected = {"q": 0, "dq": n, "qd": 2 * n, "dqd": 3 * n, "ddqd": 4 * n, "M0": 5 * n, "b0": 5 * n + n * n,
                    "tau": 6 * n + n * n, "s": 7 * n + n * n, "e2": 8 * n + n * n, "xi": 9 * n + n * n,
                    "C0": 9 * n + n * n + 3}  # (added after xi: the earlier offsets unchanged)
        assert {name: IO.offset(name, n) for name in IO.names} == expected
        assert IO.size(n) == 9 * n + 2 * n * n + 3


@njit(_nrt=False)
def _compiled_reads(X, n, out):
    x = io(X, n)
    out[0] = x.q[0]
    out[1] = x.M0[n - 1, n - 1]
    out[2] = x.b0[0]
    out[3] = x.tau[n - 1]
    out[4] = x.xi[2]
    out[5] = at(IO_AT.e2, n)
    out[6] = coriolis_matrix(X, n)[n - 1, 0]


def test_compiled_offsets_and_views_equal_the_python_ones():
    for n in (2, 3, 6):
        X = np.arange(IO.size(n), dtype=float)
        v = IO.views(X, n)
        out = np.empty(7)
        _compiled_reads(X, n, out)
        assert out.tolist() == [v["q"][0], v["M0"][n - 1, n - 1], v["b0"][0], v["tau"][n - 1], v["xi"][2],
                                IO.offset("e2", n), v["C0"][n - 1, 0]]


def test_pack_and_view_round_trip_and_refuse_wrong_sizes():
    n = 3
    M = np.arange(9.0).reshape(3, 3)
    X = IO.pack(n, {"q": [1, 2, 3], "M0": M, "xi": [7, 8, 9]})
    assert IO.view(X, "q", n).tolist() == [1, 2, 3] and np.array_equal(IO.view(X, "M0", n), M)
    assert IO.view(X, "xi", n).tolist() == [7, 8, 9] and not IO.view(X, "tau", n).any()
    with pytest.raises(ValueError, match="slot 'q' holds 3 values, got 2"):
        IO.pack(n, {"q": [1, 2]})
    with pytest.raises(KeyError, match="no slot"):
        IO.pack(n, {"nope": 1.0})


def test_a_rest_slot_takes_what_follows():
    ls = np.zeros(LOOP_STATE.size(2, rest=12))
    assert LOOP_STATE.offset("line", 2) == 2 + 6 + 18 + 4 + 2 and LOOP_STATE.view(ls, "line", 2).size == 12
    with pytest.raises(ValueError, match="only the last slot"):
        VectorLayout("bad", (Slot("a", REST), Slot("b", N)))


def test_gain_slots_follow_the_dataclass_fields():
    g = SurfaceGains(sigma1=1.5, gamma2=1.3)
    v = g.packed()
    for f in dataclasses.fields(SurfaceGains):
        assert v[SurfaceSlot[f.name.upper()]] == getattr(g, f.name)
    assert [m.name.lower() for m in SurfaceSlot] == [f.name for f in dataclasses.fields(SurfaceGains)]
    slot = field_slots(SurfaceGains)
    assert list(pack_fields(g)) == [getattr(g, m.name.lower()) for m in slot]


def test_laws_that_reuse_the_surface_kernel_fill_its_layout_by_name():
    a = AblationGains(sigma3=0.7, mu1=3.0)
    v, G = a.packed(), SurfaceSlot
    assert v[G.SIGMA1] == v[G.SIGMA2] == v[G.MU2] == 0.0 and v[G.GAMMA2] == 1.0
    assert v[G.SIGMA3] == 0.7 and v[G.MU1] == 3.0 and v[G.BETA] == a.beta
    f = FixedTimeGains(sigma5=50.0)
    w = f.packed()
    assert w[G.SIGMA3] == 0.0 and w[G.SIGMA5] == 50.0 and w[G.BETA] == f.beta
    with pytest.raises(KeyError, match="missing"):
        pack_as(SurfaceGains, sigma1=1.0)


def test_the_implicit_parameters_are_packed_by_name():
    d = Discretization(discretization="implicit", adapt_leakage=0.2, xi_max=(1.0, 2.0, 3.0), startup="ramp",
                       startup_time=0.01, governor_acceleration=5.0, box_projection="clip", anti_windup=False)
    p = d.packed(0.25, 1e3)
    v = {name: IMPLICIT_PARAMS.view(p, name, 0) for name in IMPLICIT_PARAMS.names}
    assert v["c_i"][0] == 0.25 and v["leakage"][0] == 0.2 and v["xi_max"].tolist() == [1.0, 2.0, 3.0]
    assert v["ramp"][0] == 0.01 and v["governor_acceleration"][0] == 5.0 and v["projection"][0] == 1.0
    assert v["anti_windup"][0] == 0.0 and v["rate_limit"][0] == 1e3


def test_loop_parameters_are_packed_by_name():
    spec = RunSpec(plant_dt=1e-4, control_dt=1e-3, t_final=1.0, q0=(0.0, 0.0), dq0=(0.0, 0.0),
                   sensor=SensorSpec(delay=2, q_resolution=(1e-3, 0.5), velocity="none", noise_q=(0.0, 0.1)),
                   estimator=EstimatorSpec(kind="eso", accel_noise=0.5, disturbance_noise=2.0, predict_delay=True),
                   actuator=ActuatorSpec(rate_limit=100.0), max_abs_state=5.0, max_abs_torque=7.0)
    lp = spec.loop_params()
    assert lp.size == len(LoopParam) + 2 * 2 and LP_JOINTS == len(LoopParam)  # per joint: steps, variances
    assert lp[LoopParam.REAL_SENSOR] == 1.0 and lp[LoopParam.DELAY] == 2.0
    assert lp[LP_JOINTS:].tolist() == [1e-3, 0.5, 1e-6 / 12, 0.25 / 12 + 0.1**2]
    assert lp[LoopParam.NO_VELOCITY] == 1.0 and lp[LoopParam.ALPHA] == 1.0 and lp[LoopParam.ESTIMATOR] == 3.0
    assert lp[LoopParam.QA] == 0.25 and lp[LoopParam.QW] == 4.0
    assert lp[LoopParam.PREDICT] == 1.0 and lp[LoopParam.USES_MODEL] == 1.0 and lp[LoopParam.LIPSCHITZ] == 0.0
    assert lp[LoopParam.RATE] == pytest.approx(0.1) and lp[LoopParam.PERIOD] == 1e-3
    assert lp[LoopParam.MAX_STATE] == 5.0 and lp[LoopParam.MAX_TAU] == 7.0
    # tau_prev, x_hat (3 n), cov (9 n), work_M (n^2), work_r (n); a line of 3 entries of 3 n
    one = RunSpec(plant_dt=1e-4, t_final=1.0, q0=(0.0,), dq0=(0.0,), sensor=SensorSpec(delay=2))
    assert one.loop_state(1).size == 1 + 3 + 9 + 1 + 1 + 3 * 3
