"""Drawing plots in forked processes: ``fork_call`` (a function in a child process, its exit
status back to the parent) and ``PlotWorker``, a process forked before the simulation so that
matplotlib (0.4 s to import) loads while the run computes.

``fosmc run`` starts a PlotWorker first thing; after the run it saves the result and calls
``draw(directory)``: the worker loads the result and draws the standard plots (itself in two
processes, [`fosmc.plots.save_figures`][fosmc.plots.save_figures]), and ``draw`` waits for it. Without a POSIX
``fork`` (or with other threads running, which a fork would leave stranded) nothing is forked:
``PlotWorker.draw`` returns False and ``save_figures`` draws in this process. This module
imports nothing heavy.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import traceback
from pathlib import Path
from typing import Callable


def can_fork() -> bool:
    return hasattr(os, "fork") and threading.active_count() == 1


def fork_call(fn: Callable[[], object]) -> int:
    """Run ``fn()`` in a forked child, which exits with 0 (1 after printing the traceback of an
    exception) without running this process's exit handlers; returns the child's pid."""
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:
        code = 0
        try:
            result = fn()
            code = result if isinstance(result, int) else 0
        except BaseException:  # noqa: BLE001 - reported to the parent through the exit status
            traceback.print_exc()
            code = 1
        os._exit(code)
    return pid


def wait(pid: int) -> int:
    """The exit status of the child ``pid``, once it has exited."""
    _, status = os.waitpid(pid, 0)
    return os.waitstatus_to_exitcode(status)


class PlotWorker:
    def __init__(self) -> None:
        self._pid: int | None = None
        if not can_fork():
            return
        read_end, write_end = os.pipe()

        def serve() -> int:
            os.close(write_end)
            return _serve(read_end)

        self._pid = fork_call(serve)
        os.close(read_end)
        self._write_end = write_end

    @property
    def forked(self) -> bool:
        """A worker process exists (no fork was possible otherwise: the caller draws itself)."""
        return self._pid is not None

    def draw(self, directory: str | Path) -> bool:
        """Draw the standard plots of the run saved in ``directory`` and wait; False when there is
        no worker (then nothing was drawn)."""
        if self._pid is None:
            return False
        os.write(self._write_end, f"{Path(directory).resolve()}\n".encode())
        code = self._join()
        if code != 0:
            raise RuntimeError(f"drawing the plots failed (exit status {code}; its traceback is above)")
        return True

    def close(self) -> None:
        """Let the worker go without drawing (the run failed); safe to call twice."""
        if self._pid is not None:
            self._join()

    def _join(self) -> int:
        os.close(self._write_end)  # end of the request, or end of file: the worker exits
        code, self._pid = wait(self._pid), None
        return code


def _serve(read_end: int) -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle; it then closes us
    from . import plots
    from .result import Result

    data = b""
    while not data.endswith(b"\n"):
        chunk = os.read(read_end, 4096)
        if not chunk:
            return 0
        data += chunk
    directory = data.decode().strip()
    plots.save_figures(plots.standard_plots(Result.load(directory)), directory, processes=2)
    return 0
