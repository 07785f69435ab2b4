"""The one place that sets how fosmc's compiled kernels are built, and how a compiled loop calls
a control law it does not know at compile time.

Kernel options (``kernel``):

* ``cache=True``: compiled code is stored on disk, so a new process does not recompile
  (see ``_cache_guard`` for why stale entries are dropped; it runs when this module is imported,
  which every compiled module does first).
* ``nogil=True``: batches run kernels on several threads at once.
* ``_nrt=False``: the kernels allocate nothing, so numba's reference-counted runtime is not
  needed; without it, passing and slicing arrays costs no atomic reference-count updates,
  which were most of the time of a step (a GL step: 117 ns with NRT, 34 ns without).
  A kernel that tried to allocate would fail to compile, which keeps them allocation-free.
* ``fast=True`` adds reassociation (no contraction into FMA, no finite-math assumptions) so the
  sums over exponential modes vectorise. Such kernels are never inlined at numba's IR level:
  inlined into callers with other flags they would round differently, and the sliding-mode
  loop amplifies last-bit differences. This does not make every caller run one machine code:
  numba links a copy of the callee's optimised IR into each caller (``linkonce_odr``), the
  JIT resolves the weak symbol to whichever copy it loaded first, and LLVM may re-optimise a
  copy in its caller's context. Measured: the implicit law on ``hardware`` gives 1-ulp
  differences in a few isolated torque samples between a run in a fresh process and the same
  run after other laws were compiled in that process, and the streaming and offline GL
  operators differ in the last bit when one kernel comes from the cache and the other is
  compiled fresh (``test_streaming_equals_offline`` checks their bit equality in a fresh process
  with an empty cache for that reason).
  So results are bit-reproducible run by run in a fresh process (how the reference arrays are
  compared), not across every compile history.
* ``inline=True`` inlines the kernel into its callers at numba's IR level.

Control laws, compiled models and the plant's step (``compile_law``, ``handle``, ``call_law``, ``call_mass_bias``,
``call_plant_period``): a law's kernel is a plain Python
function ``step(P, L, S, X)`` (see [`fosmc.controllers.law`][fosmc.controllers.law]) compiled here with one fixed
signature. Compiled code calls it, and a compiled model's ``mass_bias`` kernel, through its
address, an integer: the loops are compiled once for every law and model (a function passed as a numba argument would make numba compile the loop
again for each law and in each process), and crossing from Python costs nothing extra (a
numba first-class function argument costs about 10 us to unbox). The compiled loop calls the
plant's step (``plant_period``) and the estimator's kernels the same way, so a run compiles them
only when it uses them (the paper's run takes the loop's closed-form path and has no estimator). With ``NUMBA_DISABLE_JIT=1``
the handle is the Python function itself and the same code runs interpreted.
"""

from __future__ import annotations

import functools
import importlib.machinery
import importlib.util
import sys
from pathlib import Path

import numpy as np


def _preload_cython_blas() -> None:
    """When numba sets up its compiler it checks for BLAS with ``import scipy.linalg.cython_blas``,
    which runs the whole ``scipy.linalg`` package (0.1 s, an eighth of a CLI run) for one
    extension module. Load that module by itself first; numba then finds it (BLAS works as
    before, ``tests/test_jit.py``) and ``scipy.linalg`` is imported only by code that uses it.
    Anything unexpected (another scipy layout, no scipy) leaves the normal import to happen."""
    name = "scipy.linalg.cython_blas"
    if name in sys.modules or "scipy.linalg" in sys.modules:
        return
    try:
        spec = importlib.util.find_spec("scipy")
        folder = Path(spec.origin).parent / "linalg"
        files = sorted(folder.glob("cython_blas*" + importlib.machinery.EXTENSION_SUFFIXES[0]))
        if not files:
            return
        loader = importlib.machinery.ExtensionFileLoader(name, str(files[0]))
        module = importlib.util.module_from_spec(importlib.util.spec_from_file_location(name, files[0], loader=loader))
        loader.exec_module(module)
        sys.modules[name] = module
    except Exception:  # noqa: BLE001 - an optimisation only: numba imports scipy.linalg itself
        sys.modules.pop(name, None)


_preload_cython_blas()

from numba import config as _numba_config  # noqa: E402
from numba import njit, types  # noqa: E402

from ._cache_guard import ensure_fresh_cache  # noqa: E402

ensure_fresh_cache()

# Reassociation lets LLVM vectorise the sums over exponential modes. No 'contract': with it LLVM
# fuses multiply-adds differently in freshly compiled code and in code loaded from numba's cache
# (measured: the first run after a compile and every later run differed in the last bits), and
# FMA also makes results depend on the CPU. No 'nnan'/'ninf': non-finite values still
# propagate, so divergence is still detected.
_FASTMATH = {"reassoc", "nsz", "arcp"}

JIT_DISABLED = bool(_numba_config.DISABLE_JIT)


def kernel(fn=None, *, inline: bool = False, fast: bool = False):
    if inline and fast:
        raise ValueError("a fast kernel must not be inlined (see the module docstring)")
    options = dict(cache=True, nogil=True, _nrt=False, inline="always" if inline else "never")
    if fast:
        options["fastmath"] = set(_FASTMATH)
    if fn is None:
        return lambda f: njit(**options)(f)
    return njit(**options)(fn)


@kernel(inline=True)
def at(c, n):
    """The offset a n + b n^2 + c of a slot, from its coefficients c = (a, b, c) (the ``at``
    tuples of [`fosmc.slots.VectorLayout`][fosmc.slots.VectorLayout]: compile-time constants, so this folds away)."""
    return c[0] * n + c[1] * n * n + c[2]


_VEC = types.Array(types.float64, 1, "C")
_RO_VEC = types.Array(types.float64, 1, "C", readonly=True)
# P (parameters) and L (layout and codes) are read-only: a kernel that wrote into them would not compile
LAW_ARGS = (_RO_VEC, types.Array(types.int64, 1, "C", readonly=True), _VEC, _VEC)  # S (state), X (in/out)
LAW_SIGNATURE = types.void(*LAW_ARGS)
# a model's mass_bias(p, q, dq, M, b) kernel (fosmc.models.compiled)
_MAT = types.Array(types.float64, 2, "C")
MASS_BIAS_ARGS = (_RO_VEC, _VEC, _VEC, _MAT, _VEC)
# a model's coriolis(p, q, dq, C) kernel: C(q, dq) (fosmc.models.compiled)
CORIOLIS_ARGS = (_RO_VEC, _VEC, _VEC, _MAT)
# fosmc.engines.step.actuate(kg, k, faults, act, tau, tau_del)
ACTUATE_ARGS = (types.int64, types.int64, _MAT, _VEC, _MAT, _MAT)
# the estimator's kernels (fosmc.engines.estimate): estimate(kg, n, X, lp, ls), record_acceleration(kg, tau, X, lp, ls)
ESTIMATE_ARGS = (types.int64, types.int64, _VEC, _RO_VEC, _VEC)
RECORD_ARGS = (types.int64, _VEC, _VEC, _RO_VEC, _VEC)
# fosmc.engines.step.plant_period(code, mb, p, hold, k, m, h, q, dq, tau, td_all, held, sub, q_out, dq_out, w, Mw)
PLANT_PERIOD_ARGS = (types.int64, types.int64, _RO_VEC, types.int64, types.int64, types.int64, types.float64, _VEC, _VEC,
                     _VEC, types.Array(types.float64, 2, "C", readonly=True), _MAT, _MAT, _VEC, _VEC, _MAT, _MAT)


@functools.cache
def compile_law(step):
    """The compiled kernel of a law: ``step(P, L, S, X)`` with float64/int64 contiguous vectors."""
    if JIT_DISABLED:
        return step
    return njit(LAW_SIGNATURE, cache=True, nogil=True, _nrt=False)(step)


def handle(compiled, args=LAW_ARGS) -> int:
    """What compiled code needs to call ``compiled`` (a numba dispatcher) with argument types
    ``args``: the address of that overload, compiled here if it is not yet. With the JIT
    disabled, the Python function itself."""
    if JIT_DISABLED:
        return getattr(compiled, "py_func", compiled)  # type: ignore[return-value]
    if tuple(args) not in compiled.overloads:
        compiled.compile(tuple(args))
    cres = compiled.overloads[tuple(args)]
    return cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name)


def handle_array(handles) -> np.ndarray:
    """Handles as the int64 vector compiled code reads (objects when the JIT is disabled)."""
    return np.array(handles, dtype=object if JIT_DISABLED else np.int64)


if JIT_DISABLED:

    def call_law(h, P, L, S, X):
        h(P, L, S, X)

    def call_mass_bias(h, p, q, dq, M, b):
        h(p, q, dq, M, b)

    def call_coriolis(h, p, q, dq, C):
        h(p, q, dq, C)

    def call_actuate(h, kg, k, faults, act, tau, tau_del):
        h(kg, k, faults, act, tau, tau_del)

    def call_plant_period(h, *args):
        h(*args)

    call_estimate = call_record = call_plant_period

    def view1(vec, start, length):
        return vec[start : start + length]

    def view2(vec, start, rows, cols):
        return vec[start : start + rows * cols].reshape((rows, cols))

    def stack_vector(size):
        return np.empty(size)

else:
    from numba.core import cgutils
    from numba.extending import intrinsic
    from numba.np.arrayobj import populate_array

    def _compatible(given, wanted) -> bool:
        if isinstance(wanted, types.Integer):
            return isinstance(given, types.Integer)
        if isinstance(wanted, types.Float):
            return isinstance(given, (types.Float, types.Integer))
        return (isinstance(given, types.Array) and given.ndim == wanted.ndim and given.layout == "C"
                and given.dtype == wanted.dtype and (given.mutable or not wanted.mutable))

    def _address_call(wanted: tuple):
        """An intrinsic ``f(handle, *args)`` calling the compiled function at address ``handle``
        with numba's own calling convention (as a direct call between two compiled functions
        would: the callee's exceptions propagate). Arguments are cast to ``wanted``."""

        def typer(typingctx, h, *given):
            if not isinstance(h, types.Integer) or len(given) != len(wanted):
                return None
            if not all(_compatible(g, w) for g, w in zip(given, wanted)):
                return None

            def codegen(context, builder, signature, args):
                fnty = context.call_conv.get_function_type(types.void, wanted)
                fnptr = builder.inttoptr(args[0], fnty.as_pointer())
                vals = [context.cast(builder, v, g, w) for v, g, w in zip(args[1:], signature.args[1:], wanted)]
                status, _ = context.call_conv.call_function(builder, fnptr, types.void, wanted, vals)
                with cgutils.if_unlikely(builder, status.is_error):
                    context.call_conv.return_status_propagate(builder, status)
                return context.get_dummy_value()

            return types.void(h, *given), codegen

        return typer

    def _call_law(typingctx, h, P, L, S, X):
        return _address_call(LAW_ARGS)(typingctx, h, P, L, S, X)

    def _call_mass_bias(typingctx, h, p, q, dq, M, b):
        return _address_call(MASS_BIAS_ARGS)(typingctx, h, p, q, dq, M, b)

    def _call_coriolis(typingctx, h, p, q, dq, C):
        return _address_call(CORIOLIS_ARGS)(typingctx, h, p, q, dq, C)

    def _call_actuate(typingctx, h, kg, k, faults, act, tau, tau_del):
        return _address_call(ACTUATE_ARGS)(typingctx, h, kg, k, faults, act, tau, tau_del)

    def _call_plant_period(typingctx, h, code, mb, p, hold, k, m, step, q, dq, tau, td_all, held, sub, q_out, dq_out, w,
                           Mw):  # numba's intrinsics take no *args
        return _address_call(PLANT_PERIOD_ARGS)(typingctx, h, code, mb, p, hold, k, m, step, q, dq, tau, td_all, held,
                                                sub, q_out, dq_out, w, Mw)

    def _call_estimate(typingctx, h, kg, n, X, lp, ls):
        return _address_call(ESTIMATE_ARGS)(typingctx, h, kg, n, X, lp, ls)

    def _call_record(typingctx, h, kg, tau, X, lp, ls):
        return _address_call(RECORD_ARGS)(typingctx, h, kg, tau, X, lp, ls)

    call_law = intrinsic(_call_law)
    call_law.__doc__ = "``call_law(handle, P, L, S, X)``: run the law kernel at ``handle``."
    call_mass_bias = intrinsic(_call_mass_bias)
    call_mass_bias.__doc__ = "``call_mass_bias(handle, p, q, dq, M, b)``: run the model kernel at ``handle``."
    call_coriolis = intrinsic(_call_coriolis)
    call_coriolis.__doc__ = "``call_coriolis(handle, p, q, dq, C)``: run the model's Coriolis kernel at ``handle``."
    call_actuate = intrinsic(_call_actuate)
    call_actuate.__doc__ = "``call_actuate(handle, kg, k, faults, act, tau, tau_del)``: fosmc.engines.step.actuate."
    call_estimate = intrinsic(_call_estimate)
    call_estimate.__doc__ = "``call_estimate(handle, kg, n, X, lp, ls)``: fosmc.engines.estimate.estimate at ``handle``."
    call_record = intrinsic(_call_record)
    call_record.__doc__ = ("``call_record(handle, kg, tau, X, lp, ls)``: fosmc.engines.estimate.record_acceleration "
                           "at ``handle``.")
    call_plant_period = intrinsic(_call_plant_period)
    call_plant_period.__doc__ = "``call_plant_period(handle, ...)``: run fosmc.engines.step.plant_period at ``handle``."

    def _view(context, builder, vec_type, vec, first, shape, strides, out_type):
        src = context.make_array(vec_type)(context, builder, vec)
        out = context.make_array(out_type)(context, builder)
        itemsize = context.get_constant(types.intp, context.get_abi_sizeof(context.get_data_type(vec_type.dtype)))
        populate_array(out, data=builder.gep(src.data, [first], inbounds=True),
                       shape=cgutils.pack_array(builder, shape),
                       strides=cgutils.pack_array(builder, [builder.mul(s, itemsize) for s in strides]),
                       itemsize=itemsize, meminfo=src.meminfo, parent=src.parent)
        return out._getvalue()

    @intrinsic
    def view1(typingctx, vec, start, length):
        """``vec[start : start + length]`` without the bounds normalisation of a slice (the
        layouts in L are built to fit their vectors)."""
        if not (isinstance(vec, types.Array) and vec.ndim == 1 and vec.layout == "C"):
            return None

        def codegen(context, builder, signature, args):
            first, size = (context.cast(builder, v, t, types.intp) for v, t in zip(args[1:], signature.args[1:]))
            return _view(context, builder, signature.args[0], args[0], first, [size], [context.get_constant(types.intp, 1)],
                         signature.return_type)

        return vec(vec, start, length), codegen

    @intrinsic
    def view2(typingctx, vec, start, rows, cols):
        """``vec[start : start + rows * cols]`` as a C-contiguous (rows, cols) view, without the
        runtime call that ``reshape`` makes (a contiguous 1-D vector is all this ever views)."""
        if not (isinstance(vec, types.Array) and vec.ndim == 1 and vec.layout == "C"):
            return None
        out_type = types.Array(vec.dtype, 2, "C", readonly=not vec.mutable)

        def codegen(context, builder, signature, args):
            first, n_rows, n_cols = (context.cast(builder, v, t, types.intp)
                                     for v, t in zip(args[1:], signature.args[1:]))
            return _view(context, builder, signature.args[0], args[0], first, [n_rows, n_cols],
                         [n_cols, context.get_constant(types.intp, 1)], out_type)

        return out_type(vec, start, rows, cols), codegen

    @intrinsic
    def stack_vector(typingctx, size):
        """A float64 scratch vector of ``size`` elements (a compile-time constant) on the stack
        of the calling function: working memory for a kernel that may not allocate (the
        loops run without numba's runtime). Uninitialised; it lives until that function
        returns."""
        if not isinstance(size, types.IntegerLiteral):
            return None
        n = size.literal_value
        out_type = types.Array(types.float64, 1, "C")

        def codegen(context, builder, signature, args):
            length = context.get_constant(types.intp, n)
            data = cgutils.alloca_once(builder, context.get_data_type(types.float64), size=length)
            out = context.make_array(out_type)(context, builder)
            itemsize = context.get_constant(types.intp, 8)
            populate_array(out, data=data, shape=cgutils.pack_array(builder, [length]),
                           strides=cgutils.pack_array(builder, [itemsize]), itemsize=itemsize, meminfo=None)
            return out._getvalue()

        return out_type(size), codegen
