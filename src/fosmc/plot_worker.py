"""A process that draws a run's plots, forked before the simulation so that matplotlib (0.4 s
to import) loads while the run computes.

``fosmc run`` starts one first thing; after the run it saves the result and calls
``draw(directory)``: the worker loads the result and draws the standard plots (itself in two
processes, :func:`fosmc.plots.save_figures`), and ``draw`` waits for it. Without a POSIX
``fork`` (or with other threads running) no worker starts and ``draw`` returns False: the caller
draws the plots itself. This module imports nothing heavy.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import traceback
from pathlib import Path


class PlotWorker:
    def __init__(self) -> None:
        self._pid: int | None = None
        if not hasattr(os, "fork") or threading.active_count() > 1:
            return
        read_end, write_end = os.pipe()
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            os.close(write_end)
            os._exit(_serve(read_end))  # leave without running the parent's exit handlers
        os.close(read_end)
        self._pid, self._write_end = pid, write_end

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
        _, status = os.waitpid(self._pid, 0)
        self._pid = None
        return os.waitstatus_to_exitcode(status)


def _serve(read_end: int) -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle; it then closes us
    try:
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
    except BaseException:  # noqa: BLE001 - reported to the parent through the exit code
        traceback.print_exc()
        return 1
