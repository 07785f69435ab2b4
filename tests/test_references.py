import numpy as np
import pytest

from fosmc.disturbances import make_disturbance, paper_disturbance
from fosmc.errors import ConfigError
from fosmc.references import make_reference, paper_reference

T = np.linspace(0.0, 3.0, 3001)


def refs():
    return [
        paper_reference(),
        make_reference("constant", 2, value=[0.1, -0.3]),
        make_reference("sinusoid", 3, offset=[0, 1, 2], amplitude=[1, 0.5, 0.2], frequency=[1, 3, 7], phase=[0, 1, 2]),
        make_reference("quintic", 2, start=[0, 1], goal=[1, -1], t0=0.5, duration=2.0),
    ]


@pytest.mark.parametrize("ref", refs(), ids=["paper", "constant", "sinusoid", "quintic"])
def test_analytic_derivatives_match_finite_differences(ref):
    q, dq, ddq = ref.evaluate(T)
    h = T[1] - T[0]
    keep = np.ones(T.size, bool)
    keep[[0, -1]] = False
    if hasattr(ref, "t0"):  # the jerk jumps at the ends of the motion: central differences are O(h) there
        for kink in (ref.t0, ref.t0 + ref.duration):
            keep &= np.abs(T - kink) > 1.5 * h
    scale = max(1, np.abs(ddq).max())
    np.testing.assert_allclose(np.gradient(q, h, axis=0)[keep], dq[keep], atol=2e-5 * scale)
    np.testing.assert_allclose(np.gradient(dq, h, axis=0)[keep], ddq[keep], atol=2e-4 * scale)


def test_paper_reference_values():
    q, dq, ddq = paper_reference().evaluate(np.array([0.0, 50.0]))
    np.testing.assert_allclose(q[0], [0.65, 1.75])
    np.testing.assert_allclose(dq[0], [-1.0, 1.0])
    np.testing.assert_allclose(ddq[0], [8.2, -7.0])
    np.testing.assert_allclose(q[1], [1.45, 1.25])


def test_quintic_is_rest_to_rest():
    ref = make_reference("quintic", 2, start=[0, 1], goal=[1, -1], t0=0.5, duration=2.0)
    q, dq, ddq = ref.evaluate(np.array([0.0, 0.5, 2.5, 4.0]))
    np.testing.assert_allclose(q[[0, 1]], [[0, 1], [0, 1]])
    np.testing.assert_allclose(q[[2, 3]], [[1, -1], [1, -1]])
    np.testing.assert_allclose(dq, 0, atol=1e-12)
    np.testing.assert_allclose(ddq, 0, atol=1e-12)


def test_paper_disturbance_values():
    t = np.array([0.0, 0.3, 1.7])
    d = paper_disturbance().evaluate(t)
    np.testing.assert_allclose(d[:, 0], 0.2 * np.sin(t) + 0.5 * np.sin(10 * t))
    np.testing.assert_allclose(d[:, 1], 0.2 * np.cos(2 * t) + 0.5 * np.sin(10 * t), atol=1e-15)


def test_constant_and_sinusoid_disturbances():
    t = np.linspace(0, 1, 11)
    np.testing.assert_allclose(make_disturbance("constant", 2, value=[1.0, -2.0]).evaluate(t), [[1.0, -2.0]] * 11)
    d = make_disturbance("sinusoid", 1, offset=[0.5], amplitude=[2.0], frequency=[3.0], phase=[0.1]).evaluate(t)
    np.testing.assert_allclose(d[:, 0], 0.5 + 2 * np.sin(3 * t + 0.1))
    np.testing.assert_array_equal(make_disturbance("none", 3).evaluate(t), np.zeros((11, 3)))


@pytest.mark.parametrize(("call", "match"), [
    (lambda: make_reference("constant", 2, value=None), r"reference.value is required"),
    (lambda: make_reference("constant", 2, value=[1, 2, 3]), r"reference.value must be a list of 2 numbers"),
    (lambda: make_reference("paper", 3), r"has 2 joints but the plant has 3"),
    (lambda: make_reference("quintic", 1, start=[0], goal=[1], t0=0, duration=0), r"reference.duration = 0"),
    (lambda: make_disturbance("constant", 2, value=None), r"disturbance.value is required"),
    (lambda: make_disturbance("wind", 2), r"disturbance.kind = 'wind' is not one of"),
])
def test_bad_reference_and_disturbance(call, match):
    with pytest.raises(ConfigError, match=match):
        call()


@pytest.mark.parametrize("ref", refs(), ids=["paper", "constant", "sinusoid", "quintic"])
def test_compiled_reference_equals_numpy(ref):
    from fosmc.references import reference_eval

    kind, rp = ref.packed()
    q, dq, ddq = ref.evaluate(T)
    out = np.empty((3, ref.n))
    for k in range(0, T.size, 37):
        reference_eval(kind, rp, T[k], out[0], out[1], out[2])
        np.testing.assert_allclose(out, [q[k], dq[k], ddq[k]], rtol=1e-13, atol=1e-13)
