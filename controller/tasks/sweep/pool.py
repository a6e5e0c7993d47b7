"""Trials shared among ``--jobs`` workers (a simulator + controller pair each), results kept in trial order.

Each worker is opened once (``open_worker(j)``, a context manager that starts its pair and yields a
function running one trial on it), then takes the next trial not yet taken until none is left, so a
slow pair runs fewer trials. The trials' inputs (the placements) are drawn before, in trial order,
so that trial k is the same whatever the number of workers. The first error of any worker stops
every worker after its current trial, every worker is closed, and the error is raised; so does
Ctrl-C (or SIGTERM, :func:`wary.controller.tasks.sweep.command.sigterm_as_interrupt`): the first lets
each worker end its current trial; a second calls ``on_abort`` (the sweep stops its processes at
once) and waits at most ``ABORT_WAIT`` more for the workers, and later ones are ignored meanwhile.
Before, the pool waited in ``Thread.join``, which a KeyboardInterrupt can leave believing a running
thread finished: with one worker a single Ctrl-C returned at once, the interpreter exited, and the
worker's daemon thread died before closing its pair, so the simulator and controller kept running.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import TypeVar

T = TypeVar("T")

ABORT_WAIT = 5.0  # s: after on_abort, how long the workers get to close (their processes are stopped already)


def run_pooled(n: int, jobs: int, open_worker: Callable[[int], AbstractContextManager[Callable[[int], T]]],
               on_done: Callable[[int, int, T], None] | None = None,
               on_abort: Callable[[], None] | None = None) -> list[T]:
    """Run trials 0..n-1 on ``jobs`` workers; returns the results in trial order.

    Parameters
    ----------
    n: number of trials. jobs: workers (at most ``n`` are opened).
    open_worker: ``open_worker(j)`` opens worker j; entering it gives ``run(k) -> result``.
    on_done: called as ``on_done(k, j, result)`` after each trial (from worker j's thread, one at a time).
    on_abort: called (from the calling thread) on a second KeyboardInterrupt while the workers close: make
        their current trials end now (module docstring).
    """
    if n < 0 or jobs < 1:
        raise ValueError(f"expected n >= 0 trials and jobs >= 1, got {n}, {jobs}")
    results: list = [None] * n
    lock = threading.Lock()
    next_k = [0]
    stop = threading.Event()
    errors: list[BaseException] = []

    def take() -> int | None:
        with lock:
            if stop.is_set() or next_k[0] >= n:
                return None
            next_k[0] += 1
            return next_k[0] - 1

    def work(j: int) -> None:
        try:
            with open_worker(j) as run:
                while (k := take()) is not None:
                    res = run(k)
                    with lock:
                        results[k] = res
                        if on_done is not None:
                            on_done(k, j, res)
        except BaseException as exc:  # reported to the caller after every worker is closed
            with lock:
                errors.append(exc)
            stop.set()
        finally:
            closed[j].set()

    # a worker's end is an Event, not Thread.join: a KeyboardInterrupt raised in join() can leave the thread
    # marked as finished while it runs (CPython 3.11's _wait_for_tstate_lock releases the lock it did not get)
    count = min(jobs, max(n, 1))
    closed = [threading.Event() for _ in range(count)]
    threads = [threading.Thread(target=work, args=(j,), name=f"sweep-pair-{j}", daemon=True) for j in range(count)]
    for t in threads:
        t.start()
    try:
        for ev in closed:
            while not ev.wait(0.2):
                pass
    except KeyboardInterrupt:
        # no new trial starts; each worker ends its current one and closes its pair (its processes)
        stop.set()
        _close_all(closed, on_abort)
        raise
    if errors:
        raise errors[0]
    return results


def _close_all(closed: list[threading.Event], on_abort: Callable[[], None] | None) -> None:
    """Wait for every worker to close (``closed``, one Event each), whatever further interrupts arrive; the first
    of them calls ``on_abort``, after which the wait ends ``ABORT_WAIT`` s later at most (daemon threads)."""
    deadline = None
    while not all(ev.is_set() for ev in closed) and (deadline is None or time.monotonic() < deadline):
        try:
            for ev in closed:
                while not ev.wait(0.2) and (deadline is None or time.monotonic() < deadline):
                    pass
        except KeyboardInterrupt:
            if deadline is None:
                if on_abort is not None:
                    on_abort()
                deadline = time.monotonic() + ABORT_WAIT
