"""The simulator's paced loop (sim/loop.py) with a node whose physics step is slower than its period."""

from __future__ import annotations

import threading
import time

import pytest
from wary.sim.loop import MAX_CATCHUP_STEPS, catchup_batch, run_loop


class SlowNode:
    """A :class:`wary.sim.loop.Paced` node that records what the loop calls; each step takes ``step_s`` s."""

    def __init__(self, step_s: float):
        self.step_s = step_s
        self.physics_steps = 0
        self.overruns = 0
        self.viewer = None
        self.events: list[str] = []

    def process_inbox(self, now: float) -> None:
        pass

    def physics_step(self, now: float) -> None:
        time.sleep(self.step_s)  # at least this long: the loop can only fall behind
        self.physics_steps += 1
        self.events.append("step")

    def publish_joints(self) -> None:
        self.events.append("publish")

    def publish_state(self) -> None:
        pass

    def publish_obstacles(self) -> None:
        pass

    def publish_status(self) -> None:
        pass

    def arm_status(self) -> object:
        return "ENABLED"

    def teleop(self, dt: float) -> None:
        pass


def _longest_run_of_steps(events: list[str]) -> int:
    longest = run = 0
    for e in events:
        run = run + 1 if e == "step" else 0
        longest = max(longest, run)
    return longest


@pytest.mark.parametrize(("dt", "rate", "batch"), [(0.001, 500.0, 2), (0.001, 1000.0, 1), (0.001, 2000.0, 1),
                                                   (0.001, 250.0, 4), (0.002, 500.0, 1)])
def test_the_catchup_batch_is_one_publishing_period_of_steps(dt, rate, batch):
    assert catchup_batch(dt, rate) == batch


def test_a_loop_behind_its_physics_keeps_publishing_between_short_batches():
    # 1.5 ms steps at dt = 1 ms: the backlog grows until the loop resynchronises (an overrun). Before the
    # batches, the loop ran the whole backlog (up to MAX_CATCHUP_STEPS steps, 50 ms of physics) without
    # publishing once: on a loaded machine the controller then saw no measured_cp for 50 ms and stopped.
    node = SlowNode(0.0015)
    stop = threading.Event()
    run_loop(node, dt=0.001, rate=500.0, stop=stop, t0=time.monotonic(), duration=0.6)
    assert node.events.count("step") > MAX_CATCHUP_STEPS  # long enough to fall more than a resync behind
    assert node.overruns >= 1
    # a look at the publisher may come a little before its period is up: one batch more then runs first
    assert _longest_run_of_steps(node.events) <= 2 * catchup_batch(0.001, 500.0)
    assert node.events.count("publish") > MAX_CATCHUP_STEPS // 2


def test_a_loop_that_keeps_up_runs_every_step_due():
    node = SlowNode(0.0)
    run_loop(node, dt=0.001, rate=500.0, stop=threading.Event(), t0=time.monotonic(), duration=0.2)
    # the batches still work a backlog off: a loop that ran one batch per publishing period would make ~100
    assert node.physics_steps >= 150
    assert _longest_run_of_steps(node.events) <= 4
