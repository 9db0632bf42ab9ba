"""Where ``himos bench`` runs its missions, and its progress line.

In this process (``--workers 1``), in local worker processes (single-threaded BLAS each; a
worker that dies is replaced, and a run whose worker died :data:`MAX_WORKER_DEATHS` times is
recorded as failed), or on an existing Dask distributed scheduler (``--dask ADDRESS``), whose
workers have this package installed and can read the map and parameter files under the same
paths; the files are written by the client as the futures complete.
"""
from __future__ import annotations

import contextlib
import os
import sys
import time
import traceback
from typing import Iterator, Sequence, TextIO

from himos_sim.experiments.protocol import RunSpec
from himos_sim.experiments.records import error_record, execute_run

#: A run is recorded as failed once its worker process died under it this many times.
MAX_WORKER_DEATHS = 2

# --------------------------------------------------------------------------------------------
# Progress
# --------------------------------------------------------------------------------------------
def _hms(seconds: float) -> str:
    s = int(round(max(seconds, 0.0)))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


class Progress:
    """``bench: 12/48 runs done (4 earlier), 1 failed, elapsed 0:01:10, ETA 0:05:00`` on stderr.

    Redrawn in place with ``\\r`` on a terminal; otherwise (a log file) one line per 10 % of the runs
    and one at least every :attr:`LOG_EVERY_S` while runs finish, so that a campaign of hours shows
    its ETA between deciles.  The ETA weights the remaining runs by their budget (mission seconds),
    measured on this session's.
    """

    #: longest gap between two log lines while runs finish [s] (non-terminal streams)
    LOG_EVERY_S = 300.0

    def __init__(self, total: int, earlier: int, todo: Sequence[RunSpec], stream: TextIO | None = None,
                 label: str = "bench", clock=time.monotonic) -> None:
        self.clock = clock
        self.total, self.earlier, self.label = total, earlier, label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.done = earlier
        self.failed = 0
        self.left_s = float(sum(s.budget_s for s in todo))
        self.done_s = 0.0
        self.t0 = self.clock()
        self._last_decile = -1
        self._last_line = self.t0
        self._width = 0
        self.draw(force=True)

    def line(self) -> str:
        elapsed = self.clock() - self.t0
        eta = _hms(elapsed / self.done_s * self.left_s) if self.done_s > 0 else "--"
        if self.done >= self.total:
            eta = "0:00:00"
        return (f"{self.label}: {self.done}/{self.total} runs done ({self.earlier} earlier), "
                f"{self.failed} failed, elapsed {_hms(elapsed)}, ETA {eta}")

    def update(self, spec: RunSpec, failed: bool) -> None:
        self.done += 1
        self.failed += int(failed)
        self.done_s += spec.budget_s
        self.left_s = max(self.left_s - spec.budget_s, 0.0)
        self.draw()

    def draw(self, force: bool = False) -> None:
        text = self.line()
        if self.tty:
            pad = max(self._width - len(text), 0)
            self._width = len(text)
            self.stream.write("\r" + text + " " * pad)
            self.stream.flush()
            return
        decile = int(10 * self.done / self.total) if self.total else 10
        now = self.clock()
        if force or decile > self._last_decile or now - self._last_line >= self.LOG_EVERY_S:
            self._last_decile, self._last_line = decile, now        # done only grows
            self.stream.write(text + "\n")
            self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


# --------------------------------------------------------------------------------------------
# Executors
# --------------------------------------------------------------------------------------------
@contextlib.contextmanager
def _single_threaded_blas():
    """Worker processes inherit one BLAS/OpenMP thread each (the pool uses the cores)."""
    names = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    old = {n: os.environ.get(n) for n in names}
    for n in names:
        os.environ.setdefault(n, "1")
    try:
        yield
    finally:
        for n, v in old.items():
            if v is None:
                os.environ.pop(n, None)
            else:
                os.environ[n] = v


def _iter_inline(specs: Sequence[RunSpec]) -> Iterator[tuple[RunSpec, dict]]:
    for s in specs:
        yield s, execute_run(s)


def _iter_processes(specs: Sequence[RunSpec], workers: int) -> Iterator[tuple[RunSpec, dict]]:
    """Run in ``workers`` local processes; yield (spec, record) as runs finish."""
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    ctx = mp.get_context("forkserver")      # no fork of a possibly threaded parent
    with contextlib.suppress(Exception):
        ctx.set_forkserver_preload(["himos_sim.experiments.bench"])
    deaths: dict[str, int] = {}
    queue = list(specs)
    while queue:
        with _single_threaded_blas():
            pool = ProcessPoolExecutor(max_workers=min(workers, len(queue)), mp_context=ctx)
        futures = {pool.submit(execute_run, s): s for s in queue}
        queue = []
        clean = False
        try:
            pending = set(futures)
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    spec = futures[fut]
                    try:
                        rec = fut.result()
                    except BrokenProcessPool:
                        deaths[spec.key] = deaths.get(spec.key, 0) + 1
                        if deaths[spec.key] >= MAX_WORKER_DEATHS:
                            yield spec, error_record(
                                spec, f"WorkerDied: the worker process died {deaths[spec.key]} times "
                                      "while this run was queued or running (killed, or out of memory)")
                        else:
                            queue.append(spec)
                        continue
                    except Exception as exc:       # e.g. the spec could not be pickled
                        rec = error_record(spec, exc)
                    yield spec, rec
            clean = True
        finally:
            if clean:
                pool.shutdown(wait=True)
            else:                                  # interrupted, or the pool broke
                procs = list((getattr(pool, "_processes", None) or {}).values())
                pool.shutdown(wait=False, cancel_futures=True)
                for p in procs:                   # our own workers, by their process object
                    with contextlib.suppress(Exception):
                        if p.is_alive():
                            p.terminate()
                for p in procs:
                    with contextlib.suppress(Exception):
                        p.join(timeout=5)


def _iter_dask(specs: Sequence[RunSpec], address: str) -> Iterator[tuple[RunSpec, dict]]:
    """Submit every run to the Dask scheduler at ``address``; yield records as futures complete."""
    import uuid

    from distributed import Client, as_completed

    try:
        client = Client(address, timeout="10s", set_as_default=False)
    except OSError as exc:
        raise OSError(f"cannot connect to the Dask scheduler at {address}: {exc}") from None
    futures = {}
    try:
        tag = uuid.uuid4().hex[:8]
        for s in specs:
            fut = client.submit(execute_run, s, key=f"himos-bench-{s.key}-{tag}", pure=False)
            futures[fut.key] = (fut, s)
        for fut in as_completed([f for f, _ in futures.values()], loop=client.loop):
            _, spec = futures.pop(fut.key)
            try:
                rec = fut.result()
            except Exception as exc:              # the task itself failed (e.g. KilledWorker)
                tb = None
                with contextlib.suppress(Exception):
                    tb = "".join(traceback.format_tb(fut.traceback())) + f"{type(exc).__name__}: {exc}"
                rec = error_record(spec, exc, tb=tb)
            fut.release()
            yield spec, rec
    finally:
        with contextlib.suppress(Exception):
            if futures:
                client.cancel([f for f, _ in futures.values()])
        client.close()
