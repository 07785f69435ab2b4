import numpy as np
import pytest

from fosmc._jit import kernel


def test_fast_kernels_are_never_inlined():
    with pytest.raises(ValueError, match="must not be inlined"):
        kernel(inline=True, fast=True)


def test_kernels_cannot_allocate():
    @kernel
    def allocating(n):
        return np.empty(n).sum()

    with pytest.raises(Exception):
        allocating(3)


def test_kernels_work_on_caller_arrays():
    @kernel
    def add_into(a, b):
        for i in range(a.shape[0]):
            a[i] += b[i]

    a = np.arange(3.0)
    add_into(a, np.ones(3))
    np.testing.assert_array_equal(a, [1.0, 2.0, 3.0])


def test_numba_still_has_blas():
    """fosmc._jit loads scipy's cython_blas by itself (start-up): numba's BLAS-backed functions work."""
    import sys

    from numba import njit

    import fosmc._jit  # noqa: F401

    @njit
    def matmul(a, b):
        return a @ b

    a = np.arange(9.0).reshape(3, 3)
    np.testing.assert_array_equal(matmul(a, a), a @ a)
    assert "scipy.linalg.cython_blas" in sys.modules
