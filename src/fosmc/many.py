"""Many runs, one API: ``run_many(jobs, *, backend, logging, ...)`` and its streaming form
``iter_runs``. Batches ([`fosmc.batch`][fosmc.batch]), studies ([`fosmc.sweep`][fosmc.sweep]), the reproduction and
the claims all go through here, so every run gets the same failure policy and the same record.

* A job is a [`Config`][fosmc.config.Config], or a [`Job`][fosmc.many.Job] naming a config source and its
  overrides; the config is then read inside the worker, so a bad key is a failed run, not a
  failed batch.
* Failure policy: a run that diverges is a record with status ``diverged``, its message and the
  metrics of what it computed; any other exception is status ``error`` with the exception's type
  and message; the other runs go on.
* Backends: ``serial`` (this thread), ``threads`` (the compiled loop releases the GIL, so
  compiled runs use every core without copying anything between processes; Python-driven runs,
  Pinocchio or MuJoCo, hold the GIL), ``processes`` (spawned local workers: every run on its own
  core) and ``dask`` (``scheduler``: ``"local-cluster"`` or a scheduler address). Worker
  processes and Dask get the runs in batches of about 50 ms of work ([`BatchSize`][fosmc.many.BatchSize]), and
  their records come back batch by batch, so neither side holds more than a few batches.
* ``logging``: ``full`` keeps each Result, ``decimated`` every ``decimate``-th sample, ``metrics``
  only the summary, so thousands of runs fit in memory.
* Warnings: a record holds the warnings fosmc issued for its run (ignored config keys, the
  step-size warning); the serial, process and Dask backends also catch any other warning raised
  during the run (Python's warning filters are process-wide, so threads cannot).
"""

from __future__ import annotations

import collections
import contextlib
import itertools
import json
import os
import signal
import time
import warnings
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence, Sized

import numpy as np

from .errors import ConfigError, DivergenceError, OptionError

BACKENDS = ("serial", "threads", "processes", "dask")
LOGGING = ("full", "decimated", "metrics")
SCHEDULER_TIMEOUT = 5.0  # s: how long a Dask scheduler address may take to answer


@dataclass(frozen=True)
class Job:
    """One run: ``config`` itself, or the config ``base`` (a built-in name or TOML path) with
    ``overrides`` (dotted keys), read where the run executes. ``key`` identifies the run in its
    record (a study's run_id)."""

    config: Any = None
    base: str | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)
    key: str = ""

    def load(self):
        if self.config is not None:
            return self.config.with_overrides(dict(self.overrides)) if self.overrides else self.config
        from .config import load_config

        return load_config(self.base or "paper", dict(self.overrides))


@dataclass(frozen=True, eq=False)
class RunRecord:
    """The outcome of one run: ``status`` ``ok``, ``diverged`` or ``error``; ``summary`` the
    metrics (None for an error); ``result`` as ``logging`` asked (None for ``metrics``)."""

    index: int
    key: str
    overrides: Mapping[str, Any]
    status: str
    message: str
    warnings: tuple[str, ...]
    wall_time: float
    summary: dict[str, Any] | None
    result: Any = None

    def row(self) -> dict[str, Any]:
        """The record as one flat table row: key (``run_id``), the overridden keys (lists and
        tables as JSON), status, message, warnings, wall time and every metric (per joint in
        columns ``e_rms_1``, ...)."""
        row: dict[str, Any] = {"run_id": self.key, "status": self.status, "message": self.message,
                               "warnings": "; ".join(self.warnings)}
        row.update({k: json.dumps(v) if isinstance(v, (list, tuple, dict)) else v for k, v in self.overrides.items()})
        if self.summary is not None:
            row.update(flatten(self.summary))
        row["wall_time"] = self.wall_time
        return row


def flatten(summary: dict[str, Any]) -> dict[str, Any]:
    """Numbers of a summary as columns (lists become ``name_1``, ``name_2``, ...; None is NaN)."""
    row: dict[str, Any] = {}
    for key, value in summary.items():
        if isinstance(value, (list, tuple)):
            for j, v in enumerate(value, start=1):
                row[f"{key}_{j}"] = np.nan if v is None else float(v)
        elif isinstance(value, (int, float)) or value is None:
            row[key] = np.nan if value is None else float(value)
    return row


def decimate_result(r, every: int):
    """Every ``every``-th sample of a Result (the last sample is always kept)."""
    return r.thinned(every, keep_full=False)


def execute(job: Job, index: int = 0, *, logging: str = "metrics", decimate: int = 10,
            save_dir: str | None = None, catch_warnings: bool = True) -> RunRecord:
    """One run under the failure policy (never raises for a failing run). Top level, so a
    process or Dask worker can run it."""
    from .build import run
    from .outputs import run_summary

    t0 = time.perf_counter()
    caught: list = []
    context = warnings.catch_warnings(record=True) if catch_warnings else contextlib.nullcontext(None)
    with context as recorded:
        if recorded is not None:
            warnings.simplefilter("always")
        try:
            cfg = job.load()
            try:
                result, status, message = run(cfg), "ok", ""
            except DivergenceError as e:
                result, status, message = e.result, "diverged", str(e)
            summary = run_summary(result, cfg)
            if save_dir is not None:
                result.save(Path(save_dir) / (job.key or str(index)))
        except Exception as e:  # noqa: BLE001 - a failing run is data, not a crash of the batch
            result, summary, status, message = None, None, "error", f"{type(e).__name__}: {e}"
        caught = [str(w.message) for w in (recorded or [])]
    own = tuple(result.info.warnings) if result is not None else ()
    kept = result if logging == "full" or result is None else \
        decimate_result(result, decimate) if logging == "decimated" else None
    return RunRecord(index, job.key, dict(job.overrides), status, message, tuple(dict.fromkeys([*own, *caught])),
                     time.perf_counter() - t0, summary, kept)


def _as_job(item) -> Job:
    return item if isinstance(item, Job) else Job(config=item)


@contextlib.contextmanager
def executor(backend: str, workers: int, scheduler: str | None = None):
    """A concurrent.futures executor for ``backend`` (see the module docstring)."""
    if backend == "threads":
        with ThreadPoolExecutor(max_workers=workers) as pool:
            yield pool
    elif backend == "processes":
        # spawn: workers must not inherit numba or thread state from a forked parent
        with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"),
                                 initializer=_ignore_sigint) as pool:
            yield pool
    else:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise ConfigError("the dask backend needs Dask: pip install 'fosmc[distributed]'") from None
        address = scheduler or "local-cluster"
        if address == "local-cluster":
            with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cluster, Client(cluster) as client:
                yield client.get_executor()
        else:
            try:
                client = Client(address, timeout=SCHEDULER_TIMEOUT)
            except (OSError, TimeoutError) as e:
                raise OptionError("--scheduler", address, "the address of a running Dask scheduler",
                                  reason=f"could not be reached within {SCHEDULER_TIMEOUT:g} s ({type(e).__name__}); "
                                         "start one (dask scheduler) or use --scheduler local-cluster") from None
            with client:
                yield client.get_executor()


def _ignore_sigint() -> None:
    """Workers leave Ctrl-C to the parent, which flushes what finished and stops them."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def check_options(backend: str, logging: str, decimate: int, workers: int | None) -> None:
    if backend not in BACKENDS:
        raise OptionError("backend", backend, f"one of {BACKENDS}")
    if logging not in LOGGING:
        raise OptionError("logging", logging, f"one of {LOGGING}")
    if not (isinstance(decimate, int) and decimate >= 1):
        raise OptionError("decimate", decimate, ">= 1")
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise OptionError("workers", workers, ">= 1")


IN_FLIGHT_PER_WORKER = 4  # tasks submitted ahead of the workers (the rest are drawn as they free up)
# A task sent to a worker process carries several runs, so short runs do not each pay the
# pool's queues, pickling and wake-ups (a fifth of a 3 ms run): as many as take about
# BATCH_SECONDS by the runs finished so far, at most MAX_BATCH. An interrupt loses at most the
# runs of the tasks in flight, a fraction of a second of work.
BATCH_SECONDS = 0.05
MAX_BATCH = 256


def execute_batch(items: Sequence[tuple[int, Job]], opts: dict[str, Any]) -> list[RunRecord]:
    """[`execute`][fosmc.many.execute] of each (index, job), in order: one task of a worker process."""
    return [execute(job, i, **opts) for i, job in items]


class BatchSize:
    """How many runs the next task carries: about ``seconds`` of work by the mean wall time of
    the runs seen so far (one until a run has finished), between 1 and ``largest``."""

    def __init__(self, seconds: float = BATCH_SECONDS, largest: int = MAX_BATCH):
        self.seconds, self.largest = seconds, largest
        self.runs, self.wall = 0, 0.0

    def seen(self, records: Sequence[RunRecord]) -> None:
        self.runs += len(records)
        self.wall += sum(r.wall_time for r in records)

    def next(self) -> int:
        if not self.runs or self.wall <= 0:
            return 1
        return max(1, min(self.largest, int(self.seconds * self.runs / self.wall)))


def iter_runs(jobs: Iterable, *, backend: str = "threads", workers: int | None = None, scheduler: str | None = None,
              logging: str = "metrics", decimate: int = 10, save_dir: str | None = None,
              poll: float | None = None, pool=None) -> Iterator[RunRecord | None]:
    """Run ``jobs`` (any iterable, read as workers free up) and yield each record as it
    completes (index = position in ``jobs``). With ``poll`` (seconds), also yields None
    whenever that long passes without a completion, so a caller can flush its work. Worker
    processes (``processes``, ``dask``) get the runs in batches ([`BatchSize`][fosmc.many.BatchSize]).
    ``pool``: an [`executor`][fosmc.many.executor] of ``backend`` the caller opened (and closes), for work it
    sends the same workers first; by default the runs get their own.

    On an interrupt (KeyboardInterrupt) the runs already finished are yielded first, the runs
    not started are cancelled, and the interrupt propagates; local worker processes ignore
    SIGINT, so Ctrl-C in a terminal stops the study, not each worker with its own traceback."""
    check_options(backend, logging, decimate, workers)
    items = (_as_job(j) for j in jobs)
    opts = dict(logging=logging, decimate=decimate, save_dir=save_dir)
    if backend == "serial":
        for i, job in enumerate(items):
            yield execute(job, i, **opts)
        return
    first = next(items, None)
    if first is None:
        return
    items = itertools.chain([first], items)
    n_workers = workers or os.cpu_count() or 1
    if isinstance(jobs, Sized):
        n_workers = min(n_workers, len(jobs))
    isolated = backend != "threads"  # one run per process at a time: its warnings can be caught
    opts["catch_warnings"] = isolated
    size = BatchSize(largest=MAX_BATCH if isolated else 1)  # threads share memory: nothing to batch
    numbered = enumerate(items)
    if pool is not None:
        yield from _stream(pool, numbered, n_workers, size, opts, poll)
        return
    with executor(backend, n_workers, scheduler) as own:
        yield from _stream(own, numbered, n_workers, size, opts, poll)


def _stream(pool, numbered: Iterator[tuple[int, Job]], n_workers: int, size: BatchSize, opts: dict,
            poll: float | None) -> Iterator[RunRecord | None]:
    """iter_runs on an open executor: batches kept IN_FLIGHT_PER_WORKER per worker ahead."""
    pending: set[Future] = set()

    def top_up() -> None:
        while len(pending) < IN_FLIGHT_PER_WORKER * n_workers:
            batch = list(itertools.islice(numbered, size.next()))
            if not batch:
                return
            pending.add(pool.submit(execute_batch, batch, opts))

    top_up()
    ready: collections.deque[RunRecord] = collections.deque()  # finished, not yet handed to the caller
    try:
        while pending:
            done, pending = wait(pending, timeout=poll, return_when=FIRST_COMPLETED)
            if not done:
                yield None
            for fut in done:
                records = fut.result()
                size.seen(records)
                ready.extend(records)
            top_up()  # before handing records over: the workers stay busy meanwhile
            while ready:
                yield ready[0]
                ready.popleft()
    except KeyboardInterrupt:  # raised here, or thrown in by the caller (drain_after_interrupt)
        if ready:
            ready.popleft()  # the caller was handling it when the interrupt came
        finished = [f for f in pending if f.done() and not f.cancelled() and f.exception() is None]
        _cancel(pending, pool)
        yield from ready
        for fut in finished:
            yield from fut.result()
        raise
    except BaseException:  # the caller stopped reading (an error, or close()): drop the queued runs
        _cancel(pending, pool)
        raise


def drain_after_interrupt(runs: Iterator[RunRecord | None]) -> Iterator[RunRecord]:
    """After a KeyboardInterrupt reached the caller of [`iter_runs`][fosmc.many.iter_runs] (while it handled a
    record), the records that had finished meanwhile; the caller then re-raises."""
    try:
        record = runs.throw(KeyboardInterrupt())
        while True:
            if record is not None:
                yield record
            record = next(runs)
    except (KeyboardInterrupt, StopIteration):
        return


def _cancel(pending: set[Future], pool) -> None:
    """Drop the queued runs and stop a local process pool now (its running runs are lost)."""
    processes = dict(getattr(pool, "_processes", None) or {})  # before shutdown, which forgets them
    with contextlib.suppress(Exception):
        pool.shutdown(wait=False, cancel_futures=True)
    if not processes:  # threads or Dask: cancel what has not started
        for f in pending:
            f.cancel()
        return
    # a process pool's own manager thread cancels its queued futures (cancelling them here races
    # with it and makes it raise); the workers ignore SIGINT, so end them
    for proc in list(processes.values()):
        with contextlib.suppress(Exception):
            proc.terminate()


def run_many(jobs: Sequence, *, backend: str = "threads", workers: int | None = None, scheduler: str | None = None,
             logging: str = "metrics", decimate: int = 10, save_dir: str | None = None,
             progress: Callable[[int, int], None] | None = None) -> list[RunRecord]:
    """Run every job (see the module docstring); records come back in the order of ``jobs``.
    ``progress(done, total)`` is called as runs finish."""
    out: list[RunRecord | None] = [None] * len(jobs)
    done = 0
    for rec in iter_runs(jobs, backend=backend, workers=workers, scheduler=scheduler, logging=logging,
                         decimate=decimate, save_dir=save_dir):
        out[rec.index] = rec
        done += 1
        if progress is not None:
            progress(done, len(jobs))
    return [r for r in out if r is not None]


__all__ = ["Job", "RunRecord", "run_many", "iter_runs", "execute", "execute_batch", "BatchSize", "decimate_result",
           "flatten", "BACKENDS", "LOGGING"]
