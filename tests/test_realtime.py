import numpy as np
import pytest

from fosmc.config import load_config
from fosmc.realtime import RealTimeController
from fosmc.build import build_scenario, run


def _closed_loop(rt, sc, cfg, steps):
    """Drive the compiled plant from Python with the real-time controller."""
    h = cfg.sim.dt
    q, dq = np.array(cfg.initial.q0), np.array(cfg.initial.dq0)
    td = sc.disturbance.evaluate(np.arange(2 * steps + 1) * (h / 2))
    taus = []
    for k in range(steps):
        tau = rt.step(k * h, q, dq).copy()
        taus.append(tau)
        qn, dqn = np.empty(2), np.empty(2)
        sc.plant.step(q, dq, tau, td[2 * k : 2 * k + 3], h, qn, dqn)
        q, dq = qn, dqn
    return np.array(taus)


@pytest.mark.parametrize("overrides", [{}, {"controller.kind": "aftfosmc"}, {"controller.caputo": True},
                                       {"controller.discretization": "implicit", "actuator.torque_limit": 40.0,
                                        "controller.governor_acceleration": 2.0, "controller.startup": "ramp"},
                                       {"controller.kind": "aftfosmc", "controller.discretization": "implicit"},
                                       {"reference.kind": "quintic", "reference.start": [0.5, 2.0],
                                        "reference.goal": [1.0, 1.0], "reference.duration": 0.1}])
def test_realtime_loop_equals_simulate(overrides):
    cfg = load_config("paper", {"sim.t_final": 0.2, **overrides})
    sc = build_scenario(cfg)
    taus = _closed_loop(RealTimeController(sc.controller, sc.reference), sc, cfg, 2000)
    ref = run(cfg)
    np.testing.assert_allclose(taus, ref.tau[:2000], rtol=1e-12, atol=1e-12)


def test_save_restore_and_reset():
    cfg = load_config("paper", {"sim.t_final": 0.1})
    sc = build_scenario(cfg)
    rt = RealTimeController(sc.controller, sc.reference)
    q, dq = np.array([0.5, 2.0]), np.array([0.1, -0.2])
    first = [rt.step(k * 1e-4, q, dq).copy() for k in range(100)]
    snap = rt.save()
    a = [rt.step(k * 1e-4, q, dq).copy() for k in range(100, 150)]
    rt.restore(snap)
    b = [rt.step(k * 1e-4, q, dq).copy() for k in range(100, 150)]
    np.testing.assert_array_equal(a, b)
    assert rt.steps == 150
    rt.reset()
    again = [rt.step(k * 1e-4, q, dq).copy() for k in range(100)]
    np.testing.assert_array_equal(first, again)
    with pytest.raises(ValueError, match="snapshot must have shape"):
        rt.restore(snap[:-1])


_NO_ALLOCATION = """
import tracemalloc
import numpy as np
from fosmc.build import build_scenario
from fosmc.config import load_config
from fosmc.realtime import RealTimeController

sc = build_scenario(load_config("paper"))
rt = RealTimeController(sc.controller, sc.reference)
q, dq = np.array([0.5, 2.0]), np.zeros(2)
out = rt.step(0.0, q, dq)
tracemalloc.start()
base = tracemalloc.get_traced_memory()[0]
for k in range(1, 2001):
    assert rt.step(k * 1e-4, q, dq) is out
current, peak = tracemalloc.get_traced_memory()
tracemalloc.stop()
assert current - base < 1024 and peak - base < 4096, (current - base, peak - base)
"""


def test_step_allocates_no_arrays():
    """In a process of its own: tracemalloc counts every thread's allocations, and a test
    runner's worker threads (pytest-xdist's) allocate while the loop runs."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", _NO_ALLOCATION], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]


def test_needs_a_compiled_reference():
    sc = build_scenario(load_config("paper"))

    class NoPack:
        def evaluate(self, t):
            raise AssertionError

    with pytest.raises(TypeError, match="needs a compiled reference"):
        RealTimeController(sc.controller, NoPack())


class PythonNominal:
    """The two-link arm seen as an opaque Python model (forces the Python-evaluated nominal path)."""

    def __init__(self, arm):
        self.arm, self.n = arm, arm.n

    def mass_and_bias(self, q, dq, M, b):
        M[:] = self.arm.mass_matrix(q)
        b[:] = self.arm.bias(q, dq)


def test_python_nominal_model_gives_the_same_torques():
    from fosmc.controllers import AFoIFxTSM

    cfg = load_config("paper", {"sim.t_final": 0.2})
    sc = build_scenario(cfg)
    c = sc.controller
    other = AFoIFxTSM(PythonNominal(c.nominal), c.gains, c.adaptation, c.options, control_dt=c.control_dt,
                      horizon=c.horizon)
    a = _closed_loop(RealTimeController(c, sc.reference), sc, cfg, 1000)
    b = _closed_loop(RealTimeController(other, sc.reference), sc, cfg, 1000)
    np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-9)


def test_six_joint_realtime_controller_equals_simulate():
    from extras import EXAMPLES, require

    require("mujoco")
    cfg = load_config(EXAMPLES / "arm6" / "config.toml", {"sim.t_final": 0.05})
    sc = build_scenario(cfg)
    ref = run(cfg)
    rt = RealTimeController(sc.controller, sc.reference)
    taus = np.array([rt.step(ref.t[k], ref.q[k], ref.dq[k]).copy() for k in range(ref.t.size)])
    np.testing.assert_allclose(taus, ref.tau, rtol=1e-12, atol=1e-12)
    with pytest.raises(Exception, match=r"q and dq must have shape \(6,\)"):
        rt.step(0.0, np.zeros(2), np.zeros(2))


def test_wrong_shapes_are_rejected_before_the_compiled_step():
    from fosmc.errors import ShapeError

    sc = build_scenario(load_config("paper"))
    rt = RealTimeController(sc.controller, sc.reference)
    with pytest.raises(ShapeError, match=r"q and dq must have shape \(2,\), got \(3,\) and \(2,\)"):
        rt.step(0.0, np.zeros(3), np.zeros(2))
    st = sc.controller.init_state()
    with pytest.raises(ShapeError, match=r"qd must have shape \(2,\) for a 2-joint controller, got \(1,\)"):
        sc.controller.step(st, np.zeros(2), np.zeros(2), np.zeros(1), np.zeros(2), np.zeros(2))
