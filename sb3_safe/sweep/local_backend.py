"""The local backend of the sweep: spawned worker processes (and a serial one, in this process, for debugging).

The local backend keeps ``workers`` long-lived worker processes (``spawn`` context, one torch thread each) fed
through pipes. It does not use ``concurrent.futures.ProcessPoolExecutor``: when one of its workers dies (killed,
out of memory, a segfault in a simulator) the whole executor breaks and every pending run fails with
``BrokenProcessPool``. Here the parent knows which run each worker holds, reports that run as crashed, starts a
fresh worker and goes on with the others. On Ctrl-C the workers mark their runs as interrupted and stop, and
:class:`~sb3_safe.sweep.runner.SweepInterrupted` carries the rows of all runs.
"""

from __future__ import annotations

import ctypes
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection, wait
from typing import Any, cast

import torch as th

from sb3_safe.sweep.runner import (
    SweepInterrupted,
    failed_result,
    interrupted_result,
    not_started_result,
    read_result,
    run_one,
)

#: prctl(2) option: the signal this process gets when its parent dies
_PR_SET_PDEATHSIG = 1


def _interrupt_once(signum: int, frame: Any) -> None:
    """SIGINT handler of a worker: the first Ctrl-C interrupts the run, later ones (the parent forwards it) wait."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    raise KeyboardInterrupt


def _exit_with_parent(parent: int, interval: float = 1.0) -> None:
    """End this worker when the sweep's process is gone (SIGTERM or SIGKILL, say): an orphaned worker would go on
    training a run that the same command, run again, resumes in another process. Its checkpoints are written
    atomically, so ending it at any moment loses only the steps since the last one.

    On Linux the kernel kills the worker the moment the parent dies (``PR_SET_PDEATHSIG``); a worker left to notice
    it by polling could finish and mark its run meanwhile. Elsewhere, and for a parent that died before the request
    was made, a thread polls the parent's pid every ``interval`` seconds.
    """
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # no prctl in this libc: the thread below does it
            pass
    if os.getppid() != parent:
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(interval)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _worker_loop(conn: Connection, parent: int | None = None) -> None:
    """Worker process: receive run specs, answer ``("done", result)``, ``("error", traceback)`` or
    ``("interrupted", None)`` (Ctrl-C: the run marked its folder, the worker ends); None stops."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    if parent is not None:
        _exit_with_parent(parent)
    signal.signal(signal.SIGINT, _interrupt_once)
    # the parent started this process with SIGINT blocked (a Ctrl-C while it imported would print a traceback); one
    # that arrived meanwhile is delivered now, to the handler
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    try:
        th.set_num_threads(1)
        while True:
            spec = conn.recv()
            if spec is None:
                return
            try:
                conn.send(("done", run_one(spec)))
            except Exception:
                conn.send(("error", traceback.format_exc()))
    except KeyboardInterrupt:
        try:
            conn.send(("interrupted", None))
        except (OSError, ValueError):
            pass
    finally:
        # the process ends now: a Ctrl-C during its exit (atexit handlers) must not print a traceback
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_serial(
    specs: Sequence[dict[str, Any]], on_result: Callable[[dict[str, Any]], None] | None = None
) -> list[dict[str, Any]]:
    """Run ``specs`` one after the other in this process (debugging: no spawn; a hard crash ends the sweep).

    A run that raises is reported as failed and the next one starts, as in the other backends.
    """
    rows: list[dict[str, Any]] = []
    for index, spec in enumerate(specs):
        try:
            row = run_one(spec)
        except KeyboardInterrupt:
            rows.append(interrupted_result(spec))
            if on_result is not None:
                on_result(rows[-1])
            raise SweepInterrupted(rows + [not_started_result(s) for s in specs[index + 1 :]]) from None
        except Exception:
            row = failed_result(spec, "failed", traceback.format_exc())
        rows.append(row)
        if on_result is not None:
            on_result(row)
    return rows


class _WorkerPool:
    """Long-lived spawned workers, each holding at most one run; a dead worker's run is reported as crashed."""

    #: seconds the workers get after a Ctrl-C to mark their runs and exit before they are killed
    interrupt_grace = 15.0

    def __init__(self, specs: Sequence[dict[str, Any]], pending: list[int], report: Callable[[int, dict[str, Any]], None]):
        self.specs = specs
        self.pending = pending
        self.report = report
        self.ctx = mp.get_context("spawn")
        self.busy: dict[Connection, tuple[Any, int | None]] = {}  # parent end -> (process, index of its run)

    def start_worker(self) -> None:
        parent_end, child_end = self.ctx.Pipe()
        process = self.ctx.Process(target=_worker_loop, args=(child_end, os.getpid()), daemon=True)
        # started with SIGINT blocked (the mask is inherited): the worker takes it once its handler is in place; here
        # it stays pending for the moment of the start, not lost
        mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            process.start()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        child_end.close()
        self.busy[parent_end] = (process, None)
        self.assign(parent_end)

    def assign(self, conn: Connection) -> None:
        """Give the worker the next pending run, or stop it when none is left."""
        process, _ = self.busy[conn]
        if self.pending:
            index = self.pending.pop()
            conn.send(self.specs[index])
            self.busy[conn] = (process, index)
        else:
            conn.send(None)
            process.join(timeout=10)
            del self.busy[conn]

    def handle(self, conn: Connection) -> None:
        """A message or the death of the worker behind ``conn``."""
        process, index = self.busy[conn]
        try:
            kind, payload = conn.recv()
        except (EOFError, OSError):  # the worker died while holding a run
            process.join(timeout=5)
            del self.busy[conn]
            if index is not None:
                code = process.exitcode
                why = f"killed by signal {-code}" if code is not None and code < 0 else f"exit code {code}"
                self.report(
                    index,
                    failed_result(
                        self.specs[index],
                        "crashed",
                        f"worker process died ({why}); the same command resumes the run from its last resume checkpoint",
                    ),
                )
            if self.pending:
                self.start_worker()
            return
        assert index is not None
        if kind == "done":
            self.report(index, payload)
        elif kind == "interrupted":
            del self.busy[conn]
            self.report(index, interrupted_result(self.specs[index]))
            return
        else:
            self.report(index, failed_result(self.specs[index], "failed", payload))
        self.assign(conn)

    def stop_after_interrupt(self) -> None:
        """Ctrl-C: pass it on to the busy workers, let them mark their runs, then end them."""
        for process, _ in self.busy.values():
            if process.is_alive() and process.pid is not None:
                os.kill(process.pid, signal.SIGINT)  # a worker started with the parent's SIGINT ignores a repeat
        deadline = time.time() + self.interrupt_grace
        while self.busy and time.time() < deadline:
            for ready in wait(list(self.busy), timeout=max(deadline - time.time(), 0.01)):
                conn = cast(Connection, ready)  # wait() returns the objects it was given: our connections
                process, index = self.busy.pop(conn)
                try:
                    conn.recv()
                except (EOFError, OSError):
                    pass
                if index is not None:
                    self.report(index, interrupted_result(self.specs[index]))
        for conn, (process, index) in list(self.busy.items()):
            process.kill()
            process.join(timeout=5)
            if index is not None:
                self.report(index, interrupted_result(self.specs[index]))
            del self.busy[conn]

    def run(self, workers: int) -> None:
        try:
            for _ in range(min(workers, len(self.pending))):
                self.start_worker()
            while self.busy:
                sentinels = {self.busy[conn][0].sentinel: conn for conn in self.busy}
                for item in wait([*self.busy, *sentinels]):
                    # a worker's sentinel stands for its connection; the other items are our connections
                    conn = sentinels[item] if isinstance(item, int) else cast(Connection, item)
                    if conn in self.busy:
                        self.handle(conn)
        except KeyboardInterrupt:
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not cut the clean-up short
            try:
                self.stop_after_interrupt()
            finally:
                signal.signal(signal.SIGINT, signal.default_int_handler)
            raise
        finally:
            for conn, (process, _) in list(self.busy.items()):
                process.kill()
                conn.close()


def run_local(
    specs: Sequence[dict[str, Any]], workers: int = 2, on_result: Callable[[dict[str, Any]], None] | None = None
) -> list[dict[str, Any]]:
    """Run ``specs`` on ``workers`` spawned processes; finished runs are skipped, failed ones reported.

    :param specs: run dicts (see :func:`run_one`)
    :param workers: number of worker processes
    :param on_result: called with each run's row as soon as it is known (progress output)
    :return: one row per spec, in the order of ``specs``
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}.")
    results: dict[int, dict[str, Any]] = {}

    def report(index: int, row: dict[str, Any]) -> None:
        results[index] = row
        if on_result is not None:
            on_result(row)

    pending = []
    for index, spec in enumerate(specs):
        previous = read_result(spec["run_dir"])
        if previous is not None and not spec.get("force", False):
            report(index, {**previous, "skipped": True})
        else:
            pending.append(index)
    pending.reverse()  # pop() from the end keeps the grid order
    try:
        _WorkerPool(specs, pending, report).run(workers)
        interrupted = False
    except KeyboardInterrupt:
        interrupted = True
    rows = [results[i] if i in results else not_started_result(specs[i]) for i in range(len(specs))]
    # an interrupted run or len(results) < len(specs) without a KeyboardInterrupt here: a worker was interrupted while
    # this process was not (its SIGINT ignored, as for a job started with `cmd &` from a script, the signal sent to
    # the worker alone, or a Ctrl-C whose worker marked its run and ended before this process took the signal), and
    # the runs it left were never started
    stopped = any(row.get("status") == "interrupted" for row in results.values())
    if interrupted or stopped or len(results) < len(specs):
        raise SweepInterrupted(rows) from None
    return rows
