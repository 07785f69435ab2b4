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


CODE = """
import hashlib
from fosmc.build import run
from fosmc.config import load_config
r = run(load_config("paper", {"sim.t_final": 0.2, "sim.noise_q": 1e-4}))
print(hashlib.sha1(r.tau.tobytes() + r.xi.tobytes()).hexdigest())
"""


@pytest.mark.slow
def test_a_fresh_compile_and_the_cached_code_give_the_same_bits(tmp_path):
    """The first run after compiling and every later run (machine code loaded from numba's
    cache) must agree to the last bit; FMA contraction in the fast kernels made them differ."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    cold, warm = (subprocess.run([sys.executable, "-c", CODE], env=env, capture_output=True, text=True, check=True)
                  .stdout.strip() for _ in range(2))
    assert cold == warm
