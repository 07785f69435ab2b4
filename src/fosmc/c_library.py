"""An exported C controller (``fosmc export c``) compiled with the system C compiler and called
from Python through ctypes: how the tests prove it equal to the simulated controller, how the
benchmark times it, and how a user checks an export before it goes to the arm.

>>> lib = CLibrary.build("runs/paper-c")                      # doctest: +SKIP
>>> tau = lib.step(0.0, [0.5, 2.0], [0.0, 0.0])                  # doctest: +SKIP
>>> tau, tau_cmd, status = lib.replay(t, q, dq)                  # doctest: +SKIP

The compiler is ``$CC`` (default ``cc``), with the flags the export promises to pass:
``STRICT_FLAGS`` (C99, every warning an error). A harness file (``HARNESS``) adds two entry
points for whole runs in one call: ``fosmc_replay`` (step by step through recorded inputs) and
``fosmc_time_steps`` (ns per ``fosmc_step`` over them).
"""

from __future__ import annotations

import ctypes
import json
import os
import shlex
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from .errors import CompilerError, ShapeError

STRICT_FLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror")
SOURCES = ("fosmc_controller.c", "fosmc_params.c")

HARNESS = r"""/* fosmc's test and benchmark harness around an exported controller (not part of the export). */
#define _POSIX_C_SOURCE 199309L
#include <string.h>
#include <time.h>

#include "fosmc_controller.h"

/* fosmc_init, then fosmc_step through `steps` recorded samples (row-major, FOSMC_N per row; dq NULL: none).
   Returns the first sample whose status was not FOSMC_OK, or steps. */
long fosmc_replay(long steps, const double *t, const double *q, const double *dq, double *tau, double *tau_cmd,
                  int *status)
{
    fosmc_state s;
    fosmc_real qk[FOSMC_N], dqk[FOSMC_N], tk[FOSMC_N];
    long k, first_bad = steps;
    int i;
    fosmc_init(&s);
    for (k = 0; k < steps; k++) {
        int st;
        for (i = 0; i < FOSMC_N; i++) {
            qk[i] = (fosmc_real)q[k * FOSMC_N + i];
            if (dq != NULL) dqk[i] = (fosmc_real)dq[k * FOSMC_N + i];
        }
        st = fosmc_step(&s, (fosmc_real)t[k], qk, dq == NULL ? NULL : dqk, tk);
        for (i = 0; i < FOSMC_N; i++) {
            tau[k * FOSMC_N + i] = (double)tk[i];
            tau_cmd[k * FOSMC_N + i] = (double)s.tau_cmd[i];
        }
        if (st != FOSMC_OK && first_bad == steps) {
            first_bad = k;
            *status = st;
        }
    }
    return first_bad;
}

/* ns per fosmc_step over the recorded samples, best of `reps` passes (each from fosmc_init) */
double fosmc_time_steps(long steps, const double *t, const double *q, const double *dq, long reps, double *sink)
{
    fosmc_state s;
    fosmc_real qk[FOSMC_N], dqk[FOSMC_N], tk[FOSMC_N], acc = 0;
    double best = -1.0;
    long r, k;
    int i;
    for (r = 0; r < reps; r++) {
        struct timespec a, b;
        double ns;
        fosmc_init(&s);
        clock_gettime(CLOCK_MONOTONIC, &a);
        for (k = 0; k < steps; k++) {
            for (i = 0; i < FOSMC_N; i++) {
                qk[i] = (fosmc_real)q[k * FOSMC_N + i];
                if (dq != NULL) dqk[i] = (fosmc_real)dq[k * FOSMC_N + i];
            }
            fosmc_step(&s, (fosmc_real)t[k], qk, dq == NULL ? NULL : dqk, tk);
            acc += tk[0];
        }
        clock_gettime(CLOCK_MONOTONIC, &b);
        ns = ((double)(b.tv_sec - a.tv_sec) * 1e9 + (double)(b.tv_nsec - a.tv_nsec)) / (double)steps;
        if (best < 0 || ns < best) best = ns;
    }
    *sink = (double)acc;
    return best;
}
"""


def compiler() -> list[str]:
    """The C compiler command (``$CC``, default ``cc``), or a CompilerError when there is none."""
    cc = shlex.split(os.environ.get("CC", "cc"))
    if not cc or shutil.which(cc[0]) is None:
        raise CompilerError(f"no C compiler: {cc[0] if cc else '$CC'!r} is not on PATH; install one (Debian/Ubuntu: "
                            "apt install gcc; macOS: xcode-select --install) or set CC")
    return cc


def compile_objects(src: str | os.PathLike, *, real: str = "double", flags: tuple[str, ...] = STRICT_FLAGS,
                    extra: tuple[str, ...] = (), out: str | os.PathLike | None = None, shared: bool = False) -> Path:
    """Compile an export's sources (and ``extra`` files) into ``out``: a shared library with
    ``shared``, else an object file per source in a directory. Returns the output path."""
    src = Path(src)
    cc = compiler()
    define = [] if real == "double" else [f"-DFOSMC_REAL={real}"]
    files = [str(src / f) for f in SOURCES] + [str(x) for x in extra]
    target = Path(out) if out is not None else src / ("libfosmc.so" if shared else "obj")
    if shared:
        cmd = [*cc, *flags, *define, "-fPIC", "-shared", "-I", str(src), *files, "-o", str(target), "-lm"]
    else:
        target.mkdir(parents=True, exist_ok=True)
        cmd = [*cc, *flags, *define, "-I", str(src), "-c", *files]
    done = subprocess.run(cmd, cwd=None if shared else target, capture_output=True, text=True)
    if done.returncode != 0 or done.stderr.strip():
        raise CompilerError(f"{shlex.join(cmd)} failed (exit {done.returncode}):\n{done.stderr.strip()}")
    return target


class CLibrary:
    """An exported controller compiled into a shared library, with the state struct owned here."""

    def __init__(self, path: str | os.PathLike, n: int, real: str = "double"):
        self.path = Path(path)
        self.n = n
        self.real = real
        self._ctype = ctypes.c_float if real == "float" else ctypes.c_double
        self._np = np.float32 if real == "float" else np.float64
        lib = ctypes.CDLL(str(self.path))
        lib.fosmc_state_size.restype = ctypes.c_size_t
        self.state_size = int(lib.fosmc_state_size())
        self._state = ctypes.create_string_buffer(self.state_size)
        vec = np.ctypeslib.ndpointer(dtype=self._np, flags="C_CONTIGUOUS")
        lib.fosmc_init.argtypes = [ctypes.c_void_p]
        lib.fosmc_step.argtypes = [ctypes.c_void_p, self._ctype, vec, ctypes.c_void_p, vec]
        lib.fosmc_step.restype = ctypes.c_int
        lib.fosmc_step_ref.argtypes = [ctypes.c_void_p, self._ctype, vec, ctypes.c_void_p, vec, vec, vec, vec]
        lib.fosmc_step_ref.restype = ctypes.c_int
        dbl = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
        lib.fosmc_replay.argtypes = [ctypes.c_long, dbl, dbl, ctypes.c_void_p, dbl, dbl, ctypes.POINTER(ctypes.c_int)]
        lib.fosmc_replay.restype = ctypes.c_long
        lib.fosmc_time_steps.argtypes = [ctypes.c_long, dbl, dbl, ctypes.c_void_p, ctypes.c_long,
                                         ctypes.POINTER(ctypes.c_double)]
        lib.fosmc_time_steps.restype = ctypes.c_double
        self._lib = lib
        self._tau = np.zeros(n, dtype=self._np)
        self.reset()

    @classmethod
    def build(cls, export_dir: str | os.PathLike, *, real: str = "double", out_dir: str | os.PathLike | None = None
              ) -> "CLibrary":
        """Compile the export in ``export_dir`` (with the harness) into a shared library in
        ``out_dir`` (default: a new temporary directory) and load it."""
        export_dir = Path(export_dir)
        info = json.loads((export_dir / "export.json").read_text())
        where = Path(out_dir) if out_dir is not None else Path(tempfile.mkdtemp(prefix="fosmc-c-"))
        where.mkdir(parents=True, exist_ok=True)
        harness = where / "fosmc_harness.c"
        harness.write_text(HARNESS)
        so = compile_objects(export_dir, real=real, extra=(str(harness),), out=where / f"libfosmc-{real}.so",
                             shared=True)
        return cls(so, int(info["joints"]), real)

    def reset(self) -> None:
        """fosmc_init: t = 0, the config's initial state."""
        self._lib.fosmc_init(self._state)

    def step(self, t: float, q, dq=None) -> np.ndarray:
        """One fosmc_step; returns (a copy of) the torque inside the box."""
        q = self._vector("q", q)
        dq = None if dq is None else self._vector("dq", dq)
        self.status = int(self._lib.fosmc_step(self._state, t, q, None if dq is None else dq.ctypes.data, self._tau))
        return self._tau.astype(float)

    def step_ref(self, t: float, q, dq, qd, dqd, ddqd) -> np.ndarray:
        """One fosmc_step_ref: the reference (qd, dqd, ddqd) from the caller."""
        q, qd, dqd, ddqd = (self._vector(name, a) for name, a in (("q", q), ("qd", qd), ("dqd", dqd), ("ddqd", ddqd)))
        dq = None if dq is None else self._vector("dq", dq)
        self.status = int(self._lib.fosmc_step_ref(self._state, t, q, None if dq is None else dq.ctypes.data, qd, dqd,
                                                   ddqd, self._tau))
        return self._tau.astype(float)

    def _vector(self, name: str, a) -> np.ndarray:
        a = np.ascontiguousarray(a, dtype=self._np)
        if a.shape != (self.n,):
            raise ShapeError(f"{name} must have shape ({self.n},), got {a.shape}")
        return a

    def _inputs(self, t, q, dq):
        t = np.ascontiguousarray(t, dtype=float)
        q = np.ascontiguousarray(q, dtype=float)
        if q.shape != (t.size, self.n):
            raise ShapeError(f"q must have shape ({t.size}, {self.n}), got {q.shape}")
        if dq is not None:
            dq = np.ascontiguousarray(dq, dtype=float)
            if dq.shape != q.shape:
                raise ShapeError(f"dq must have shape {q.shape}, got {dq.shape}")
        return t, q, dq

    def replay(self, t, q, dq=None) -> tuple[np.ndarray, np.ndarray, tuple[int, int] | None]:
        """fosmc_init, then fosmc_step at every row (t (T,), q and dq (T, n); dq None: NULL):
        (tau, tau_cmd, None or (first sample whose status was not FOSMC_OK, that status))."""
        t, q, dq = self._inputs(t, q, dq)
        tau, tau_cmd, status = np.empty_like(q), np.empty_like(q), ctypes.c_int(0)
        first = self._lib.fosmc_replay(t.size, t, q, None if dq is None else dq.ctypes.data, tau, tau_cmd,
                                       ctypes.byref(status))
        return tau, tau_cmd, (None if first == t.size else (int(first), int(status.value)))

    def time_steps(self, t, q, dq=None, reps: int = 5) -> float:
        """ns per fosmc_step over these inputs, best of ``reps`` passes."""
        t, q, dq = self._inputs(t, q, dq)
        sink = ctypes.c_double(0.0)
        return float(self._lib.fosmc_time_steps(t.size, t, q, None if dq is None else dq.ctypes.data, reps,
                                                ctypes.byref(sink)))


def _encoder(q: np.ndarray, resolution: np.ndarray) -> np.ndarray:
    """q rounded to each joint's encoder step, as the loops' sensor does (0: no rounding)."""
    res = np.broadcast_to(resolution, q.shape)
    safe = np.where(res > 0, res, 1.0)
    return np.where(res > 0, safe * np.floor(q / safe + 0.5), q)


def recorded_inputs(cfg, result) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """What the controller read at each control sample of a run of ``cfg``: t, the sensor's q
    (``sensor.delay`` samples old, rounded to ``sensor.q_resolution``) and dq (None without a
    velocity signal), from the logged state; sensor noise is not reproduced."""
    from .build import build_scenario

    sensor = build_scenario(cfg).spec.sensor
    steps = result.tau.shape[0]
    j = np.maximum(np.arange(steps) - sensor.delay, 0)
    return (np.ascontiguousarray(result.t[:steps]), np.ascontiguousarray(_encoder(result.q[j], sensor.resolution(result.q.shape[1]))),
            None if sensor.velocity == "none" else np.ascontiguousarray(result.dq[j]))


def closed_loop(lib: CLibrary, cfg, t_final: float | None = None) -> dict[str, np.ndarray]:
    """The config's plant (compiled RK4 at ``sim.dt``, its disturbance) controlled by the C
    library ``lib`` once per control period, driven from Python: the sensor as the config has
    it (``sensor.delay`` periods old, rounded to ``sensor.q_resolution``, dq or none) without
    noise. Returns t, q, dq (the plant's state at the samples), qd and tau (the torque applied
    over the period after each sample)."""
    from .build import build_scenario
    from .references import sample

    sc = build_scenario(cfg)
    spec = sc.spec
    h, hp, m = spec.control_dt, spec.plant_dt, spec.control_every
    sensor = spec.sensor
    steps = int(round((t_final if t_final is not None else spec.t_final) / h))
    n = lib.n
    q, dq = np.array(spec.q0, dtype=float), np.array(spec.dq0, dtype=float)
    td = sc.disturbance.evaluate(np.arange(2 * steps * m + 1) * (hp / 2))
    qs, dqs, taus = np.empty((steps + 1, n)), np.empty((steps + 1, n)), np.empty((steps, n))
    qs[0], dqs[0] = q, dq
    res = sensor.resolution(n)
    lib.reset()
    qn, dqn = np.empty(n), np.empty(n)
    for k in range(steps):
        j = max(k - sensor.delay, 0)
        taus[k] = lib.step(k * h, _encoder(qs[j], res), None if sensor.velocity == "none" else dqs[j])
        for i in range(m):
            s = k * m + i
            sc.plant.step(q, dq, taus[k], td[2 * s : 2 * s + 3], hp, qn, dqn)
            q, dq = qn.copy(), dqn.copy()
        qs[k + 1], dqs[k + 1] = q, dq
    t = np.arange(steps + 1) * h
    qd = sample(sc.reference, t)[0]
    return {"t": t, "q": qs, "dq": dqs, "qd": qd, "tau": taus}


def stack_usage(export_dir: str | os.PathLike, *, real: str = "double", root: str = "fosmc_step") -> dict:
    """Worst-case stack of ``root`` over its call graph, from the compiler's own accounting
    (GCC's ``-fcallgraph-info=su``, at the export's flags): the largest sum of frames along any
    call chain, libm's frames not included (the compiler does not know them). Returns
    {"bytes": ..., "chain": [function, ...], "frames": {function: bytes}}."""
    import re

    export_dir = Path(export_dir)
    with tempfile.TemporaryDirectory() as tmp:
        compile_objects(export_dir, real=real, flags=(*STRICT_FLAGS, "-fcallgraph-info=su"), out=Path(tmp))
        text = (Path(tmp) / "fosmc_controller.ci").read_text()
    frames, calls = {}, {}
    for title, label in re.findall(r'node: \{ title: "([^"]+)" label: "([^"]*)"', text):
        m = re.search(r"(\d+) bytes", label)
        frames[title] = int(m.group(1)) if m else 0
    for src, dst in re.findall(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', text):
        calls.setdefault(src, set()).add(dst)

    def deepest(f: str, seen: tuple = ()) -> tuple[int, list[str]]:
        below = [deepest(g, seen + (f,)) for g in calls.get(f, ()) if g not in seen]
        size, chain = max(below, default=(0, []))
        return frames.get(f, 0) + size, [f, *chain]

    start = next(t for t in frames if t.split(":")[-1] == root)
    total, chain = deepest(start)
    short = lambda t: t.split(":")[-1].split(".")[0]  # noqa: E731
    return {"bytes": total, "chain": [short(c) for c in chain], "frames": {short(t): b for t, b in frames.items() if b}}
