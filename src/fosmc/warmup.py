"""Compiling ahead of time, and saying so when it happens.

fosmc's kernels are compiled by numba on first use and kept in numba's on-disk cache, one per
machine and install. A first ``fosmc run paper`` compiles for about half a minute on 2 cores
(the closed loop, its plant step, the law); after that a run loads its kernels in well under a
second. Two things make the wait visible:

* [`announce_compiles`][fosmc.warmup.announce_compiles]: while it is active, the first compile (a cache miss) prints
one line
  on stderr, naming the kernel, saying that it happens once per install and how to do it ahead.
  The CLI's commands that run simulations use it.
* [`warmup`][fosmc.warmup.warmup] (``fosmc warmup [--all]``): runs the short simulations that compile what a user
  will need: by default what ``fosmc run paper`` and ``fosmc reproduce`` compile first (the
  compiled loop, AFoIFxTSM, the AFTFOSMC baseline); with ``all_laws`` also the ``hardware`` run
  (the semi-implicit law, the observer), every built-in law in both discretisations, the
  Python-driven engine, the plant period of runs with faults or a lag, and the real-time
  controller.

This module imports numba only inside its functions.
"""

from __future__ import annotations

import contextlib
import sys
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator, TextIO

COMPILE_NOTE = ("fosmc: compiling its kernels (the closed loop, the control law, the models; first: {name}) with "
                "numba for this machine, once per install: a first run takes about half a minute on 2 cores "
                "(`fosmc warmup` does it ahead of time)")


@contextlib.contextmanager
def announce_compiles(stream: TextIO | None = None) -> Iterator[None]:
    """Print one line on ``stream`` (stderr) at the first kernel compile inside the block."""
    from numba.core import event

    class _First(event.Listener):
        said = False

        def on_start(self, ev) -> None:
            if not self.said:
                self.said = True
                dispatcher = (ev.data or {}).get("dispatcher")
                name = getattr(getattr(dispatcher, "py_func", None), "__name__", "fosmc's kernels")
                print(COMPILE_NOTE.format(name=name), file=stream or sys.stderr, flush=True)

        def on_end(self, ev) -> None:
            pass

    with event.install_listener("numba:compile", _First()):
        yield


@dataclass(frozen=True)
class Task:
    """One short simulation that compiles what a kind of run needs."""

    label: str
    config: str
    overrides: dict[str, Any] = field(default_factory=dict)
    engine: str = "auto"
    realtime: bool = False


def tasks(all_laws: bool = False) -> list[Task]:
    """What ``warmup`` runs: the paper run and its baseline, and with ``all_laws`` the hardware
    run, every built-in law (explicit, and implicit where it has one) on the paper arm, the
    Python-driven engine and the real-time controller."""
    short = {"sim.t_final": 0.01}  # ten periods of the 1 kHz loop: the shortest run allowed
    out = [Task("the compiled loop and AFoIFxTSM (fosmc run paper)", "paper", short),
           Task("the AFTFOSMC baseline (fosmc reproduce)", "paper", {**short, "controller.kind": "aftfosmc"})]
    if not all_laws:
        return out
    from .controllers.registry import BUILTIN, get

    out.append(Task("the semi-implicit law, the observer, the 1 kHz loop (fosmc run hardware)", "hardware", short))
    for kind in BUILTIN:
        implicit = getattr(get(kind), "implicit_kernel", None) is not None
        for disc in (("explicit", "implicit") if implicit else (None,)):
            if kind in ("afoifxtsm", "aftfosmc") and disc == "explicit":
                continue  # the runs above
            over = {"controller.kind": kind, **({"controller.discretization": disc} if disc else {})}
            out.append(Task(f"{kind}{f' ({disc})' if disc else ''}", "paper", {**short, **over}))
    out.append(Task("the Python-driven engine (Pinocchio, MuJoCo plants)", "paper", short, engine="python"))
    out.append(Task("the actuator's lag and faults (fosmc.faults)", "hardware", {**short, "actuator.lag": 0.002}))
    out.append(Task("RealTimeController (paper and hardware)", "paper", short, realtime=True))
    out.append(Task("RealTimeController with the observer", "hardware", short, realtime=True))
    return out


def _run(task: Task) -> None:
    import warnings

    import numpy as np

    from .build import build_scenario
    from .config import load_config
    from .errors import StepSizeWarning
    from .realtime import RealTimeController
    from .simulate import simulate

    cfg = load_config(task.config, task.overrides)
    with warnings.catch_warnings():  # explicit laws at 1 kHz warn: only the kernels matter here
        warnings.simplefilter("ignore", StepSizeWarning)
        if task.realtime:
            rt = RealTimeController.from_config(cfg)
            q = np.array(cfg.initial.q0, dtype=float)
            if rt.estimator.kind == "none":
                rt.step(0.0, q, np.zeros_like(q))
            else:
                rt.step(0.0, q)
        else:
            simulate(build_scenario(cfg), engine=task.engine)


def warmup(all_laws: bool = False, progress: Callable[[Task, int, int], None] | None = None
           ) -> list[tuple[str, float]]:
    """Compile (or load from the cache) the kernels of [`tasks`][fosmc.warmup.tasks]; (label, seconds) per task.
    ``progress(task, i, total)`` is called before each."""
    todo = tasks(all_laws)
    out = []
    for i, task in enumerate(todo):
        if progress is not None:
            progress(task, i, len(todo))
        t0 = time.perf_counter()
        _run(task)
        out.append((task.label, time.perf_counter() - t0))
    return out
