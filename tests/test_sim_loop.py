"""The simulator's paced loop (sim/loop.py) with a node whose physics step is slower than its period."""

from __future__ import annotations

import math
import threading
import time

from wary.sim.loop import CATCHUP_BUDGET, MAX_CATCHUP_STEPS, run_loop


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


def test_a_loop_behind_its_physics_keeps_publishing_between_budgeted_runs_of_steps():
    # 1.5 ms steps at dt = 1 ms: the backlog grows until the loop resynchronises (an overrun). Before the budget,
    # the loop ran the whole backlog (up to MAX_CATCHUP_STEPS steps, 50 ms of physics) without publishing once: on
    # a loaded machine the controller then saw no measured_cp for 50 ms and stopped.
    node = SlowNode(0.0015)
    run_loop(node, dt=0.001, rate=500.0, stop=threading.Event(), t0=time.monotonic(), duration=0.6)
    assert node.events.count("step") > MAX_CATCHUP_STEPS  # long enough to fall more than a resync behind
    assert node.overruns >= 1
    # a run of steps ends once CATCHUP_BUDGET has passed: each step takes at least 1.5 ms, so at most this many
    # (twice: a look at the publisher may come a little before its period is up, and another run goes first)
    per_look = math.floor(CATCHUP_BUDGET / 0.0015) + 1
    assert _longest_run_of_steps(node.events) <= 2 * per_look < MAX_CATCHUP_STEPS
    assert node.events.count("publish") > MAX_CATCHUP_STEPS // 2


def test_without_a_budget_the_backlog_runs_back_to_back():
    # the baseline bench/sim_catchup.py compares with: the loop before the budget
    node = SlowNode(0.0015)
    run_loop(node, dt=0.001, rate=500.0, stop=threading.Event(), t0=time.monotonic(), duration=0.6, budget=math.inf)
    assert _longest_run_of_steps(node.events) > 2 * (math.floor(CATCHUP_BUDGET / 0.0015) + 1)


def test_a_loop_that_keeps_up_runs_every_step_due_in_runs_of_a_few():
    node = SlowNode(0.0)
    run_loop(node, dt=0.001, rate=500.0, stop=threading.Event(), t0=time.monotonic(), duration=0.2)
    # about 200 steps due; a loop that fell far behind would make far fewer (or resynchronise)
    assert node.physics_steps >= 150
    assert node.events.count("publish") >= 75
