"""Fractional operators against exact closed forms, their known orders, and each other."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from scipy.special import gamma

import fosmc.fractional as fr
from fosmc.errors import OptionError
from exact import SIGNALS, check_indices, exact, signal

T = 20.0
BETAS = (0.5, 0.9, 0.99)
STEPS = (1e-3, 1e-4)
TOL = 1e-8  # default SOE tolerance

# Known convergence order p per (method, operator) and the constant C of the bound C h^p
# (measured constants are 5-12; the bound leaves a 3x margin). ``floor`` is the error left
# when the scheme is exact for the signal: SOE tolerance or FFT round-off.
ORDER = {
    ("soe", "I"): lambda b: 2.0, ("soe", "D"): lambda b: 2.0 - b,
    ("pi-direct", "I"): lambda b: 2.0, ("pi-direct", "D"): lambda b: 2.0 - b,
    ("gl", "I"): lambda b: 1.0, ("gl", "D"): lambda b: 1.0,
    ("gl-direct", "I"): lambda b: 1.0, ("gl-direct", "D"): lambda b: 1.0,
}
CONST = {"I": 25.0, "D": 20.0, "gl": 40.0}
FLOOR = {"soe": 20 * TOL, "gl": 20 * TOL, "pi-direct": 1e-9, "gl-direct": 1e-9}
EXACT_FOR = {"soe": {"one", "t"}, "pi-direct": {"one", "t"}}
# the window of gl-window in the tests that run every method: 50 samples at h = 1e-3, so the ring
# buffer wraps in every run
MEMORY = {"gl-window": 0.05}


@functools.lru_cache(maxsize=None)
def errors(method: str, beta: float, h: float) -> dict[tuple[str, str], float]:
    """Max error relative to max |exact| over t >= 10 ms, per (signal, operator)."""
    t = np.arange(int(round(T / h)) + 1) * h
    X = np.column_stack([signal(s, t) for s in SIGNALS])
    I = fr.integral(X, 1 - beta, h, method=method, memory=MEMORY.get(method))
    D = fr.derivative(X, beta, h, method=method, memory=MEMORY.get(method))
    out = {}
    for j, s in enumerate(SIGNALS):
        idx = check_indices(t, s)
        for kind, A, order in (("I", I, 1 - beta), ("D", D, beta)):
            ex = exact(s, kind, order, t[idx])
            out[(s, kind)] = float(np.max(np.abs(A[idx, j] - ex)) / np.max(np.abs(ex)))
    return out


@pytest.mark.parametrize("method", ["soe", "pi-direct", "gl", "gl-direct"])
@pytest.mark.parametrize("beta", BETAS)
@pytest.mark.parametrize("h", STEPS)
def test_exact_cases_within_order_bound(method, beta, h):
    errs = errors(method, beta, h)
    for (s, kind), e in errs.items():
        if s in EXACT_FOR.get(method, ()):
            bound = FLOOR[method]
        else:
            p = ORDER[(method, kind)](beta)
            c = CONST["gl"] if method.startswith("gl") else CONST[kind]
            bound = c * h**p + FLOOR[method]
        assert e <= bound, f"{method} {kind} {s} beta={beta} h={h}: error {e:.3e} > bound {bound:.3e}"


@pytest.mark.parametrize("method", ["soe", "pi-direct", "gl", "gl-direct"])
@pytest.mark.parametrize("beta", BETAS)
def test_measured_convergence_order(method, beta):
    coarse, fine = errors(method, beta, 1e-3), errors(method, beta, 1e-4)
    checked = 0
    for key, e3 in coarse.items():
        if e3 < 10 * FLOOR[method] or key[0] in EXACT_FOR.get(method, ()):
            continue
        p = ORDER[(method, key[1])](beta)
        measured = math.log10(e3 / fine[key])
        assert measured >= p - 0.15, f"{method} {key} beta={beta}: order {measured:.2f} < {p:.2f}"
        checked += 1
    assert checked >= 2


@pytest.mark.parametrize("beta", BETAS)
def test_oustaloup_in_band_accuracy(beta):
    """A band-limited fit: within 2 % on in-band sinusoids, and its error does not shrink with h."""
    e3, e4 = errors("oustaloup", beta, 1e-3), errors("oustaloup", beta, 1e-4)
    for s in ("sin1", "sin10"):
        for kind in "ID":
            assert e4[(s, kind)] <= 2e-2
            assert e4[(s, kind)] > 0.5 * e3[(s, kind)]


def _test_input(h: float, n: int, seed: int = 0) -> np.ndarray:
    t = np.arange(n) * h
    rng = np.random.default_rng(seed)
    base = np.sin(t) + 0.3 * np.exp(-t)
    return np.column_stack([base + 0.01 * rng.standard_normal(n), 2 * base, -base + 0.5])


def _streaming_and_offline(method: str):
    h, beta = 1e-3, 0.9
    x = _test_input(h, 3001)
    op = fr.design(beta, h, (x.shape[0] - 1) * h, method=method, memory=MEMORY.get(method))
    state = op.init_state(3)
    I = np.empty_like(x)
    D = np.empty_like(x)
    for k in range(x.shape[0]):
        I[k], D[k] = op.step(state, x[k])
    memory = MEMORY.get(method)
    return (I, D, fr.integral(x, 1 - beta, h, method=method, memory=memory),
            fr.derivative(x, beta, h, method=method, memory=memory))


_FRESH = """
import sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from test_fractional import _streaming_and_offline
I, D, I_off, D_off = _streaming_and_offline(sys.argv[2])
print(int(np.array_equal(I, I_off) and np.array_equal(D, D_off)))
"""


@pytest.mark.parametrize("method", list(fr.METHODS))
def test_streaming_equals_offline(method, tmp_path):
    I, D, I_off, D_off = _streaming_and_offline(method)
    # in this process, to the last few bits (the kernels here may come from the cache or have been
    # compiled in another order: fosmc._jit on compile history) ...
    np.testing.assert_allclose(I, I_off, rtol=0, atol=1e-12 * np.abs(I).max())
    np.testing.assert_allclose(D, D_off, rtol=0, atol=1e-12 * np.abs(D).max())
    if method in ("gl-direct", "pi-direct"):  # offline is an FFT convolution
        return
    # ... and bit for bit in a fresh process with an empty numba cache, as results are compared
    import os
    import subprocess
    import sys
    from pathlib import Path

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    p = subprocess.run([sys.executable, "-c", _FRESH, str(Path(__file__).parent), method], capture_output=True,
                       text=True, env=env)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip().splitlines()[-1] == "1"


@pytest.mark.parametrize(("fast", "ref"), [("soe", "pi-direct"), ("gl", "gl-direct")])
@pytest.mark.parametrize("beta", BETAS)
def test_fast_method_equals_full_memory(fast, ref, beta):
    h = 1e-4
    x = _test_input(h, 100_001)
    for fn, order in ((fr.integral, 1 - beta), (fr.derivative, beta)):
        a, b = fn(x, order, h, method=fast), fn(x, order, h, method=ref)
        assert np.max(np.abs(a - b)) <= 20 * TOL * np.max(np.abs(b)), fn.__name__


@pytest.mark.parametrize("method", ["gl", "gl-direct"])
def test_gl_derivative_is_backward_difference_of_gl_integral(method):
    h, beta = 1e-3, 0.8
    x = _test_input(h, 5001)
    I = fr.integral(x, 1 - beta, h, method=method, memory=MEMORY.get(method))
    D = fr.derivative(x, beta, h, method=method, memory=MEMORY.get(method))
    back = np.diff(np.vstack([np.zeros((1, 3)), I]), axis=0) / h
    np.testing.assert_allclose(D, back, rtol=1e-9, atol=1e-9 * np.abs(D).max())


@pytest.mark.parametrize("method", list(fr.METHODS))
def test_step_zero_convention(method):
    h, beta = 1e-4, 0.99
    op = fr.design(beta, h, 1.0, method=method, memory=MEMORY.get(method))
    f0 = np.array([2.0, -0.5])
    I0, D0 = op.step(op.init_state(2), f0)
    if method == "oustaloup":
        assert np.all(np.isfinite(D0)) and np.all(np.sign(D0) == np.sign(f0))
        return
    np.testing.assert_allclose(D0, h ** (-beta) * f0, rtol=1e-14)
    expect_i = h ** (1 - beta) * f0 if method.startswith("gl") else np.zeros(2)
    np.testing.assert_allclose(I0, expect_i, rtol=1e-14)


@pytest.mark.parametrize("method", list(fr.METHODS))
def test_channels_are_independent_bit_for_bit(method):
    h = 1e-3
    x = _test_input(h, 2001)
    op = fr.design(0.7, h, 2.0, method=method, memory=MEMORY.get(method))
    many = op.apply(x)
    for j in range(3):
        single = op.apply(x[:, j])
        np.testing.assert_array_equal(many[0][:, j], single[0])
        np.testing.assert_array_equal(many[1][:, j], single[1])


@pytest.mark.parametrize("method", list(fr.METHODS))
def test_linearity(method):
    h = 1e-3
    x = _test_input(h, 2001)
    a, b = x[:, 0], x[:, 2]
    kw = {"method": method, "memory": MEMORY.get(method)}
    lhs = fr.derivative(2.0 * a - 3.0 * b, 0.6, h, **kw)
    rhs = 2.0 * fr.derivative(a, 0.6, h, **kw) - 3.0 * fr.derivative(b, 0.6, h, **kw)
    np.testing.assert_allclose(lhs, rhs, rtol=0, atol=1e-11 * np.abs(rhs).max())


def test_caputo_option_removes_the_start_term():
    h, beta = 1e-3, 0.7
    t = np.arange(4001) * h
    f = np.exp(-t)
    rl = fr.derivative(f, beta, h)
    cap = fr.derivative(f, beta, h, caputo=True)
    k = t > 0
    np.testing.assert_allclose(rl[k] - cap[k], t[k] ** (-beta) / gamma(1 - beta), rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(fr.derivative(np.ones(50), beta, h, caputo=True), np.zeros(50))


def test_integer_and_mixed_integral_orders():
    h = 1e-3
    t = np.arange(2001) * h
    one = np.ones_like(t)
    np.testing.assert_allclose(fr.integral(one, 1.0, h), t, atol=1e-12)
    np.testing.assert_allclose(fr.integral(t, 1.0, h), t**2 / 2, atol=1e-12)
    # I^1.5 = I^1 I^0.5: the trapezoid step on t^0.5 is O(h^1.5), GL stays O(h)
    exact_15 = t**1.5 / gamma(2.5)
    assert np.max(np.abs(fr.integral(one, 1.5, h) - exact_15)) <= 2 * h**1.5
    assert np.max(np.abs(fr.integral(one, 1.5, h, method="gl") - exact_15)) <= 2 * h
    np.testing.assert_array_equal(fr.integral(t, 0.0, h), t)
    np.testing.assert_array_equal(fr.derivative(t, 0.0, h), t)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: fr.derivative(np.ones(10), 1.0, 1e-3), r"beta = 1.0 is out of range: must satisfy 0.0 < beta < 1.0"),
        (lambda: fr.derivative(np.ones(10), -0.2, 1e-3), r"beta = -0.2 is out of range"),
        (lambda: fr.derivative(np.ones(10), float("nan"), 1e-3), r"beta = nan is out of range"),
        (lambda: fr.integral(np.ones(10), -0.5, 1e-3), r"alpha = -0.5 is out of range: must satisfy alpha >= 0"),
        (lambda: fr.integral(np.ones(10), 0.5, 0.0), r"dt = 0.0 is out of range"),
        (lambda: fr.integral(np.ones(10), 0.5, 1e-3, method="short-memory"), r"method = 'short-memory' is not one of"),
        (lambda: fr.integral(np.ones((2, 2, 2)), 0.5, 1e-3), r"x must have shape \(T,\) or \(T, n\)"),
        (lambda: fr.design(0.5, 1e-3, -1.0), r"horizon = -1.0 is out of range"),
    ],
)
def test_bad_input_names_the_field(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_full_memory_operator_refuses_to_run_past_its_horizon():
    op = fr.design(0.5, 1e-3, 0.002, method="pi-direct")
    st = op.init_state(1)
    for _ in range(op.params.size):  # far more steps than the horizon holds
        try:
            op.step(st, np.ones(1))
        except ValueError as e:
            assert "design horizon" in str(e)
            return
    pytest.fail("no error past the horizon")


def test_soe_design_size_and_accuracy():
    from fosmc.fractional.soe_design import gl_weights, gl_weights_soe, kernel_soe

    for h, k_expected in ((1e-3, 37), (1e-4, 42)):
        d = kernel_soe(0.99, h, 20.0, 1e-8)
        assert abs(d.nodes.size - k_expected) <= 3
        t = np.geomspace(h, 20.0, 3000)
        approx = np.exp(-np.outer(t, d.nodes)) @ d.weights
        exact_k = t**-0.99 / gamma(0.01)
        assert np.max(np.abs(approx / exact_k - 1)) <= 1.5e-8
    g = gl_weights_soe(0.6, 50_000, 1e-8)
    k = np.arange(1, 50_001)
    w = gl_weights(-0.4, 50_001)[1:]
    approx = (g.coeffs[None, :] * g.ratios[None, :] ** k[:, None]).sum(1)
    assert np.max(np.abs(approx / w - 1)) <= 1.5e-8


def test_streaming_state_must_match_the_channels():
    op = fr.design(0.5, 1e-3, 1.0)
    with pytest.raises(ValueError, match=r"state must have shape \(3, \d+\) for 3 channels, got \(2, \d+\)"):
        op.step(op.init_state(2), np.ones(3))


# --- gl-window: the short-memory Grunwald-Letnikov operator -----------------------------------------
def _windowed_gl(x, order, h, N):
    """h^-order sum_{j < N} w_j x_{n-j} written out (w: the coefficients of (1 - z)^order, from
    their recurrence), every sample, in numpy."""
    T = x.shape[0]
    w = np.empty(N)
    w[0] = 1.0
    for j in range(1, N):
        w[j] = w[j - 1] * (1.0 - (order + 1.0) / j)
    out = np.zeros_like(x)
    for n in range(T):
        m = min(n + 1, N)
        out[n] = h ** (-order) * (w[:m, None] * x[n::-1][:m]).sum(axis=0)
    return out


@pytest.mark.parametrize("memory", [0.001, 0.01, 0.137, 0.5])
@pytest.mark.parametrize("beta", BETAS)
def test_gl_window_is_the_windowed_sum(memory, beta):
    h = 1e-3
    x = _test_input(h, 1500)
    N = max(round(memory / h), 1)
    I = fr.integral(x, 1 - beta, h, method="gl-window", memory=memory)
    D = fr.derivative(x, beta, h, method="gl-window", memory=memory)
    np.testing.assert_allclose(I, _windowed_gl(x, beta - 1.0, h, N), rtol=1e-12, atol=1e-12 * np.abs(I).max())
    np.testing.assert_allclose(D, _windowed_gl(x, beta, h, N), rtol=1e-12, atol=1e-12 * np.abs(D).max())


def test_a_window_covering_the_run_is_gl_direct_bit_for_bit():
    h, beta = 1e-3, 0.9
    x = _test_input(h, 2001)
    full = fr.design(beta, h, 2.0, method="gl-direct").apply(x)
    for memory in (2.0, 2.001, 50.0):  # N = 2000 + 1 samples covers the run's 2001; more changes nothing
        window = fr.design(beta, h, 2.0, method="gl-window", memory=memory + h).apply(x)
        for a, b in zip(window, full):
            np.testing.assert_array_equal(a, b)


def test_the_window_error_falls_as_the_window_grows():
    """Against the exact operators on the closed-form signals: the short memory's error shrinks
    with the window, and a window as long as the run has gl-direct's (O(h)) error."""
    h, beta = 1e-3, 0.9
    t = np.arange(int(round(5.0 / h)) + 1) * h
    X = np.column_stack([signal(s, t) for s in SIGNALS])
    errs = []
    for memory in (0.1, 0.5, 2.0, 5.0 + h):
        D = fr.derivative(X, beta, h, method="gl-window", memory=memory)
        e = 0.0
        for j, s in enumerate(SIGNALS):
            idx = check_indices(t, s)
            ex = exact(s, "D", beta, t[idx])
            e = max(e, float(np.max(np.abs(D[idx, j] - ex)) / np.max(np.abs(ex))))
        errs.append(e)
    assert errs == sorted(errs, reverse=True) and errs[0] > 10 * errs[-1]
    full = fr.derivative(X, beta, h, method="gl-direct")
    np.testing.assert_allclose(fr.derivative(X, beta, h, method="gl-window", memory=5.0 + h), full, rtol=0,
                               atol=1e-12 * np.abs(full).max())


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"method": "gl-window"}, r"memory = None is required by fractional_method = 'gl-window'"),
    ({"method": "gl-window", "memory": -1.0}, r"memory = -1.0 is out of range"),
    ({"method": "soe", "memory": 0.5}, r"memory = 0.5 applies to fractional_method = 'gl-window' only"),
])
def test_the_window_is_required_and_checked(kwargs, match):
    with pytest.raises(OptionError, match=match):
        fr.design(0.9, 1e-3, 1.0, **kwargs)


def test_a_run_with_a_window_covering_it_is_the_gl_direct_run():
    from fosmc.build import build_scenario
    from fosmc.config import load_config
    from fosmc.errors import ConfigError
    from fosmc.simulate import simulate

    base = {"sim.t_final": 0.3}
    direct = simulate(build_scenario(load_config("paper", {**base, "controller.fractional_method": "gl-direct"})))
    window = simulate(build_scenario(load_config("paper", {**base, "controller.fractional_method": "gl-window",
                                                           "controller.fractional_memory": 1.0})))
    for name in ("q", "tau", "s", "xi"):
        np.testing.assert_array_equal(getattr(window, name), getattr(direct, name), err_msg=name)
    short = simulate(build_scenario(load_config("paper", {**base, "controller.fractional_method": "gl-window",
                                                          "controller.fractional_memory": 0.05})))
    assert not np.array_equal(short.tau, direct.tau)
    with pytest.raises(ConfigError, match=r"controller.fractional_memory = None .*fractional_method = 'gl-window'"):
        load_config("paper", {"controller.fractional_method": "gl-window"})
    with pytest.raises(ConfigError, match=r"controller.fractional_memory = 0.5 .*unless fractional_method = 'gl-wi"):
        load_config("paper", {"controller.fractional_memory": 0.5})
