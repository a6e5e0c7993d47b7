"""Nominal rollouts for new goals, off the control loop's critical path.

Rolling the skill out for a new goal (a DMP integrated in Python over 2000 internal steps) takes
8-15 ms here, several control periods. :class:`ThreadPlanner` does it on a worker thread: the
control loop keeps ticking (holding, or still following the previous goal) and picks the
rollout up on the first tick after it is ready. Python threads share the GIL, so the worker slows
the loop a little while it runs (the node sets a 0.2 ms switch interval), instead of stopping it
for the whole rollout. :class:`InlinePlanner` computes at once, for tests and scripts.

Both answer only the latest request: a request supersedes any earlier one still in progress.

Each planner also carries the **perception worker** (``perception``: a callable taking a job), on
which the obstacle tracker builds its scenes (:mod:`.perception`): :class:`ThreadWorker` in the
node (its own daemon thread, so that a rollout and a scene never wait for each other; the latest
job wins), running the job at once with :class:`InlinePlanner`.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass

import numpy as np

log = logging.getLogger("wary.service")


@dataclass(frozen=True)
class RolloutRequest:
    """Roll the skill out from ``start`` to ``goal`` (d,) m over ``duration`` s at ``dt`` s; ``key`` identifies it."""

    key: int
    start: np.ndarray
    goal: np.ndarray
    duration: float
    dt: float


class ThreadWorker:
    """Runs jobs (callables without arguments) on a daemon thread, one at a time; a job handed over while
    another waits replaces it (the latest wins). ``ran``: jobs run; ``replaced``: jobs never run."""

    def __init__(self, name: str = "wary-perception"):
        self._cond = threading.Condition()
        self._job = None
        self._closed = False
        self.ran = 0
        self.replaced = 0
        self._thread = threading.Thread(target=self._work, name=name, daemon=True)
        self._thread.start()

    def __call__(self, job) -> None:
        with self._cond:
            if self._job is not None:
                self.replaced += 1
            self._job = job
            self._cond.notify()

    def _work(self) -> None:
        while True:
            with self._cond:
                while self._job is None and not self._closed:
                    self._cond.wait()
                if self._closed:
                    return
                job, self._job = self._job, None
            try:
                job()
            except Exception:  # the loop keeps the scene it has
                log.exception("perception job failed")
            self.ran += 1

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify()
        self._thread.join(timeout=2.0)


def run_now(job) -> None:
    """The inline perception worker: run ``job`` at once."""
    job()


class InlinePlanner:
    """Computes each rollout when requested (and runs perception jobs at once)."""

    def __init__(self, skill):
        self.skill = skill
        self._done = None
        self.perception = run_now

    def request(self, req: RolloutRequest) -> None:
        self._done = (req.key, self.skill.rollout(req.start, req.goal, req.duration, req.dt))

    def poll(self):
        """``(key, Rollout)`` of the latest finished request, once; else None."""
        done, self._done = self._done, None
        return done

    def close(self) -> None:
        pass


class ThreadPlanner:
    """Computes rollouts on a daemon worker thread; the latest request wins. Its ``perception`` is a
    :class:`ThreadWorker` of its own."""

    def __init__(self, skill):
        self.skill = skill
        self.perception = ThreadWorker()
        self._cond = threading.Condition()
        self._pending: RolloutRequest | None = None
        self._done = None
        self._closed = False
        self._thread = threading.Thread(target=self._work, name="wary-planner", daemon=True)
        self._thread.start()

    def request(self, req: RolloutRequest) -> None:
        with self._cond:
            self._pending = req
            self._cond.notify()

    def poll(self):
        with self._cond:
            done, self._done = self._done, None
        return done

    def _work(self) -> None:
        while True:
            with self._cond:
                while self._pending is None and not self._closed:
                    self._cond.wait()
                if self._closed:
                    return
                req, self._pending = self._pending, None
            try:
                out = (req.key, self.skill.rollout(req.start, req.goal, req.duration, req.dt))
            except Exception as exc:  # reported to the loop as a failed rollout
                log.exception("rollout failed")
                out = (req.key, exc)
            with self._cond:
                if self._pending is None:  # superseded requests are dropped
                    self._done = out

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify()
        self._thread.join(timeout=2.0)
        self.perception.close()
