"""Trials shared among ``--jobs`` workers (a simulator + controller pair each), results kept in trial order.

Each worker is opened once (``open_worker(j)``, a context manager that starts its pair and yields a
function running one trial on it), then takes the next trial not yet taken until none is left, so a
slow pair runs fewer trials. The trials' inputs (the placements) are drawn before, in trial order,
so that trial k is the same whatever the number of workers. The first error of any worker stops
every worker after its current trial, every worker is closed, and the error is raised; so does
Ctrl-C.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import TypeVar

T = TypeVar("T")


def run_pooled(n: int, jobs: int, open_worker: Callable[[int], AbstractContextManager[Callable[[int], T]]],
               on_done: Callable[[int, int, T], None] | None = None) -> list[T]:
    """Run trials 0..n-1 on ``jobs`` workers; returns the results in trial order.

    Parameters
    ----------
    n: number of trials. jobs: workers (at most ``n`` are opened).
    open_worker: ``open_worker(j)`` opens worker j; entering it gives ``run(k) -> result``.
    on_done: called as ``on_done(k, j, result)`` after each trial (from worker j's thread, one at a time).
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

    threads = [threading.Thread(target=work, args=(j,), name=f"sweep-pair-{j}", daemon=True)
               for j in range(min(jobs, max(n, 1)))]
    for t in threads:
        t.start()
    try:
        for t in threads:
            while t.is_alive():
                t.join(0.2)
    except KeyboardInterrupt:
        # no new trial starts; each worker ends its current one and closes its pair (its processes)
        stop.set()
        for t in threads:
            t.join()
        raise
    if errors:
        raise errors[0]
    return results
