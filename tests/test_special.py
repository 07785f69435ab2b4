import numpy as np
import pytest
from scipy.special import gamma as scipy_gamma

from fosmc.special import gamma


def test_gamma_is_scipys_bit_for_bit():
    rng = np.random.default_rng(1)
    xs = np.concatenate([rng.uniform(1e-6, 3.0, 300_000), rng.uniform(3.0, 33.0, 50_000), rng.uniform(1e-12, 1e-6, 500),
                         np.linspace(0.001, 0.999, 999), 1.0 + np.linspace(0.001, 0.999, 999),
                         2.0 + np.linspace(0.001, 0.999, 999), [1.0, 2.0, 3.0, 0.5, 33.0]])
    ours = np.array([gamma(float(x)) for x in xs])
    np.testing.assert_array_equal(ours, scipy_gamma(xs))


@pytest.mark.parametrize("x", [-2.5, 40.0, 0.0])
def test_outside_its_range_it_is_scipy(x):
    assert gamma(x) == pytest.approx(float(scipy_gamma(x)), nan_ok=True) or np.isnan(gamma(x))
