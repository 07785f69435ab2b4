"""The one place that sets how fosmc's compiled kernels are built.

* ``cache=True``: compiled code is stored on disk, so a new process does not recompile
  (see ``_cache_guard`` for why stale entries are dropped).
* ``nogil=True``: batches run kernels on several threads at once.
* ``_nrt=False``: the kernels allocate nothing, so numba's reference-counted runtime is not
  needed; without it, passing and slicing arrays costs no atomic reference-count updates,
  which were most of the time of a step (a GL step: 117 ns with NRT, 34 ns without).
  A kernel that tried to allocate would fail to compile, which keeps them allocation-free.
* ``fast=True`` adds reassociation and contraction (no finite-math assumptions) so the sums
  over exponential modes vectorise. Such kernels are never inlined: every caller (compiled
  loop, Python-driven loop, real-time step, offline apply) then runs the same machine code and
  gets bit-identical results; inlined into callers with other flags they would round
  differently, and the sliding-mode loop amplifies last-bit differences.
* ``inline=True`` inlines the kernel into its callers at numba's IR level.
"""

from __future__ import annotations

from numba import njit

# Reassociation and FMA contraction let LLVM vectorise the sums over exponential modes. No
# 'nnan'/'ninf': non-finite values still propagate, so divergence is still detected.
_FASTMATH = {"reassoc", "contract", "nsz", "arcp"}


def kernel(fn=None, *, inline: bool = False, fast: bool = False):
    if inline and fast:
        raise ValueError("a fast kernel must not be inlined (see the module docstring)")
    options = dict(cache=True, nogil=True, _nrt=False, inline="always" if inline else "never")
    if fast:
        options["fastmath"] = set(_FASTMATH)
    if fn is None:
        return lambda f: njit(**options)(f)
    return njit(**options)(fn)
