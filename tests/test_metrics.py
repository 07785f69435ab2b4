import numpy as np
import pytest

from fosmc import metrics
from fosmc.result import Result, RunInfo


def test_rms_of_sinusoids_over_whole_periods():
    t = np.linspace(0, 2 * np.pi, 100_001)[:-1]
    e = np.column_stack([np.sin(t), 3 * np.cos(2 * t), np.full_like(t, 0.5)])
    np.testing.assert_allclose(metrics.rms(e), [1 / np.sqrt(2), 3 / np.sqrt(2), 0.5], rtol=1e-9)


def test_settling_time_uses_stay_inside_rule():
    t = np.linspace(0, 10, 10_001)
    decay = np.exp(-t)
    bump = decay.copy()
    bump[(t > 5) & (t < 5.5)] = 0.1  # re-leaves the band: settles only after the bump
    never = np.full_like(t, 1.0)
    ts = metrics.settling_time(t, np.column_stack([decay, bump, never]), 1e-2)
    assert ts[0] == pytest.approx(np.log(100), abs=1e-3)
    assert ts[1] == pytest.approx(5.5, abs=1e-3)
    assert ts[2] is None
    with pytest.raises(ValueError, match="settle_threshold"):
        metrics.settling_time(t, decay, 0.0)


def test_chattering_index_is_total_variation_per_second():
    t = np.linspace(0, 2, 2001)
    square = np.where(np.arange(t.size) % 2 == 0, 1.0, -1.0)  # jumps of 2 at every step
    smooth = np.sin(2 * np.pi * t)  # TV over one period = 4
    c = metrics.chattering_index(t, np.column_stack([square, smooth]), transient=1.0)
    assert c[0] == pytest.approx(2 * 1000 / 1.0)
    assert c[1] == pytest.approx(4.0, rel=1e-4)


def test_summary_keys_and_values():
    t = np.linspace(0, 1, 1001)
    n = t.size
    e = np.column_stack([np.exp(-10 * t), -np.exp(-5 * t)])
    z = np.zeros((n, 2))
    tau = np.column_stack([np.full(n, 2.0), np.full(n, -3.0)])
    xi = np.tile([0.1, 0.2, 0.3], (n, 1))
    r = Result(t, e, z, z, z, e, tau, z, e, e, xi, RunInfo(label="x"))
    s = metrics.summary(r, settle_threshold=1e-2, transient=0.5, t1=0.3)
    assert set(s) >= {"e_rms", "sum_rms", "settling_time", "tau_peak", "tau_rms", "chattering", "xi_final", "t1_bound"}
    assert s["sum_rms"] == pytest.approx(sum(s["e_rms"]))
    assert s["tau_peak"] == [2.0, 3.0] and s["tau_rms"] == [2.0, 3.0]
    assert s["chattering"] == [0.0, 0.0] and s["xi_final"] == [0.1, 0.2, 0.3] and s["t1_bound"] == 0.3


def test_steady_peak_ignores_the_transient_and_xi_rate_is_the_second_half_slope():
    t = np.linspace(0, 4, 4001)
    tau = np.column_stack([np.where(t < 0.5, 1e5, np.sin(3 * t)), 2.0 * np.exp(-t)])
    np.testing.assert_allclose(metrics.peak_after(t, tau, 1.0), [1.0, 2.0 * np.exp(-1.0)], rtol=1e-6)
    assert np.all(np.isnan(metrics.peak_after(t, tau, 5.0)))
    xi = np.column_stack([0.3 * t, np.minimum(t, 1.0), 0.1 * t**2])
    # second half [2, 4]: slopes 0.3, 0 and (0.1*16 - 0.1*4)/2 = 0.6
    np.testing.assert_allclose(metrics.xi_rate(t, xi), [0.3, 0.0, 0.6], atol=1e-12)


# --- the fast column reductions against numpy's axis reductions, bit for bit -----------------
def _same_bits(a, b) -> bool:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and np.array_equal(a.view(np.int64), b.view(np.int64))


def _arrays():
    """Whole logs of every shape the metrics meet: wide dynamic range, signed zeros, NaN, inf,
    a zero initial error (overshoot's signed-zero branch), one and several columns."""
    rng = np.random.default_rng(7)
    out = []
    for rows, cols in ((2001, 2), (101, 2), (11, 6), (50_001, 3), (1, 2), (7, 1)):
        x = rng.standard_normal((rows, cols)) * np.exp(rng.uniform(-30, 30, (rows, cols)))
        out.append(x)
        z = x.copy()
        z[:, 0] = np.where(rng.random(rows) < 0.5, 0.0, -0.0)
        z[0, :] = 0.0
        out.append(z)
        w = x.copy()
        w[rows // 2:, -1] = np.nan
        if rows > 3:
            w[1, 0] = np.inf
        out.append(w)
    return out


@pytest.mark.parametrize("k", range(18))
def test_column_reductions_equal_numpy_axis_reductions_bit_for_bit(k):
    x = _arrays()[k]
    with np.errstate(invalid="ignore"):
        assert _same_bits(metrics.rms(x), np.sqrt(np.mean(x**2, axis=0)))
        assert _same_bits(metrics.column_max(np.abs(x)), np.max(np.abs(x), axis=0))
        assert _same_bits(metrics.overshoot(x), np.maximum(0.0, np.max(-np.sign(x[0]) * x, axis=0)))
        t = np.arange(x.shape[0]) * 1e-3
        assert _same_bits(metrics.peak_after(t, x, t[len(t) // 2]), np.max(np.abs(x[t >= t[len(t) // 2]]), axis=0))
        y = x.copy()
        y[::3] = np.clip(y[::3], -1, 1)
        assert _same_bits(metrics.saturation_fraction(x, y, 1.0),
                          np.mean(~(x == y) | (np.abs(x) >= 1.0), axis=0))
        xi = np.abs(x[:, :3]) if x.shape[1] >= 3 else np.abs(np.column_stack([x, x[:, :1]]))
        far = np.linalg.norm(xi - xi[-1], axis=1) > 0.01 * np.linalg.norm(xi[-1])
        idx = np.nonzero(far)[0]
        assert metrics.xi_settled_after(t, xi) == (float(t[idx[-1]]) if idx.size else float(t[0]))
        d = xi - xi[-1]
        sq = d[:, 0] * d[:, 0]
        for j in range(1, d.shape[1]):
            sq += d[:, j] * d[:, j]
        assert _same_bits(np.sqrt(sq), np.linalg.norm(d, axis=1))
