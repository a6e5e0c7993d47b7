"""The simulator's paced loop: physics at 1 kHz and each publisher at its rate, on the main thread.

Paced with sleeps on the monotonic clock (never a busy wait, which would starve Zenoh's threads):
physics every ``dt`` (catching up when a sleep overshoots or a step took longer than ``dt``; more
than ``MAX_CATCHUP_STEPS`` behind, it counts an overrun and resynchronises), the joint messages at
``rate`` Hz, ``operating_state`` on change and at 1 Hz, ``scene/obstacles`` (and a rig's own
messages) at 10 Hz, the diagnostics at 1 Hz, and the ``--gui`` window at 50 Hz.

A catch-up runs physics steps for at most ``CATCHUP_BUDGET`` of wall time (8 ms) before the loop
looks at its publishers again: ``measured_cp`` never stops for longer than that plus a step, and the
backlog is still worked off in long runs of steps. Before, a loop behind by ``n`` steps ran all of
them back to back, and on a loaded machine where a step of a scene whose tool presses loose bodies
on a table (350-430 us here, against 140 us untouched) plus the publishing exceeded ``dt``, the
backlog grew to ``MAX_CATCHUP_STEPS``: ``measured_cp`` then stopped for 50 ms, the controller's
default staleness limit, and it stopped the arm. A first version of the fix bounded a catch-up to
two steps (one publishing period) instead: the publishing between them then slowed the catch-up
so much that the planar scene's loop resynchronised (dropped physics time) 2-5 times in 5 s
against once, and ``wary demo`` stopped on tracking errors.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from typing import Protocol

log = logging.getLogger("wary.sim")

MAX_CATCHUP_STEPS = 50  # physics steps behind after which the loop gives up and resyncs
CATCHUP_BUDGET = 0.008  # s of physics steps at most between two looks at the publishers
STATE_PERIOD = 1.0  # s, operating_state when nothing changes
OBSTACLES_PERIOD = 0.1  # s, scene/obstacles
STATUS_PERIOD = 1.0  # s, sim/status
STATUS_DELAY = 0.2  # s, the first sim/status after the start
TELEOP_PERIOD = 0.02  # s, the GUI window's poses and keys


class Paced(Protocol):
    """What the loop drives (:class:`wary.sim.node.SimNode`)."""

    physics_steps: int
    overruns: int
    viewer: object

    def process_inbox(self, now: float) -> None: ...
    def physics_step(self, now: float) -> None: ...
    def publish_joints(self) -> None: ...
    def publish_state(self) -> None: ...
    def publish_obstacles(self) -> None: ...
    def publish_status(self) -> None: ...
    def arm_status(self) -> object: ...
    def teleop(self, dt: float) -> None: ...


@dataclass
class Schedule:
    """When each periodic job is next due (monotonic s); ``t0`` is physics step 0's time."""

    t0: float
    pub: float
    state: float
    obstacles: float
    status: float
    teleop: float

    @classmethod
    def starting(cls, t0: float) -> Schedule:
        return cls(t0, t0, t0, t0, t0 + STATUS_DELAY, t0)


def run_loop(node: Paced, *, dt: float, rate: float, stop: threading.Event, t0: float,
             duration: float | None = None, budget: float = CATCHUP_BUDGET) -> None:
    """Drive ``node`` until ``stop`` is set (or ``duration`` s after ``t0``); ``dt`` s physics step, ``rate`` Hz.

    ``budget``: s of physics steps at most between two looks at the publishers (``math.inf`` is the
    loop before it, the baseline of ``bench/sim_catchup.py``).
    """
    when = Schedule.starting(t0)
    pub_period = 1.0 / rate
    last_state = None
    end = None if duration is None else t0 + duration
    while not stop.is_set():
        now = time.monotonic()
        if end is not None and now >= end:
            break
        _physics(node, when, now, dt, budget)
        if now >= when.pub:
            node.publish_joints()
            when.pub += pub_period  # a little late: catch up on the next turns
            if now - when.pub > 5 * pub_period:  # far behind: resynchronise
                when.pub = now + pub_period
        last_state = _state(node, when, now, last_state)
        _periodic(node, when, now)
        wake = min(when.t0 + node.physics_steps * dt, when.pub)
        delay = wake - time.monotonic()
        if delay > 0:
            time.sleep(delay)


def _physics(node: Paced, when: Schedule, now: float, dt: float, budget: float) -> None:
    """The physics steps due by ``now`` (those that fit in ``budget`` s, at least one; the loop comes back for
    the rest), after the inbox; resynchronise if more than ``MAX_CATCHUP_STEPS`` behind."""
    due = int((now - when.t0) / dt) + 1 - node.physics_steps
    if due > MAX_CATCHUP_STEPS:
        node.overruns += 1
        log.debug("overrun at step %d: %d steps late, resynchronising", node.physics_steps, due)
        when.t0 = now - node.physics_steps * dt
        due = 1
    if due > 0:
        node.process_inbox(now)
        stop_at = time.monotonic() + budget
        for _ in range(due):
            node.physics_step(now)
            if time.monotonic() >= stop_at:  # the publishers are due a look: the rest on the next turns
                break


def _state(node: Paced, when: Schedule, now: float, last_state):
    """``operating_state`` on change and every ``STATE_PERIOD``; returns the state published last."""
    status = node.arm_status()
    if status != last_state or now >= when.state:
        node.publish_state()
        if status != last_state and last_state is not None:
            log.info("operating state %s", status)
        when.state = now + STATE_PERIOD
        return status
    return last_state


def _periodic(node: Paced, when: Schedule, now: float) -> None:
    """The obstacles, the diagnostics and the GUI window, each when due."""
    if now >= when.obstacles:
        node.publish_obstacles()
        when.obstacles = now + OBSTACLES_PERIOD
    if now >= when.status:
        node.publish_status()
        when.status = now + STATUS_PERIOD
    if node.viewer is not None and now >= when.teleop:
        node.teleop(TELEOP_PERIOD)
        when.teleop = now + TELEOP_PERIOD
