import numpy as np
import pytest

from fosmc.signed_power import abs_pow_times, sig, sig_array, switch

X = np.array([-3.0, -1.0, -0.25, 0.0, 1e-12, 0.5, 2.0])


@pytest.mark.parametrize("a", [0.5, 0.9, 1.0, 1.1, 2.0])
def test_sig_is_odd_power(a):
    expected = np.array([np.sign(x) * abs(x) ** a for x in X])
    np.testing.assert_allclose([sig(x, a) for x in X], expected, rtol=1e-15)
    np.testing.assert_allclose(sig_array(X, a), expected, rtol=1e-15)
    assert sig(0.0, a) == 0.0


def test_abs_pow_times_is_zero_at_zero_even_for_negative_powers():
    assert abs_pow_times(0.0, -0.1, 5.0) == 0.0
    assert abs_pow_times(-0.5, -0.1, 2.0) == pytest.approx(0.5**-0.1 * 2.0)


def test_switching_functions():
    assert [switch(x, 0, 0.0) for x in (-2.0, 0.0, 3.0)] == [-1.0, 0.0, 1.0]
    np.testing.assert_allclose([switch(x, 1, 0.1) for x in (-1.0, -0.05, 0.0, 0.02, 5.0)], [-1, -0.5, 0, 0.2, 1])
    np.testing.assert_allclose([switch(x, 2, 0.1) for x in (-0.05, 0.3)], np.tanh([-0.5, 3.0]))
