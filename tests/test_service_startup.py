"""Start-up: a goal that arrives before the arm's first state is held (up to arm_wait), then started or rejected."""

from __future__ import annotations

import time

import numpy as np
import pytest
from wary.controller.model.types import ControllerSettings, Model
from wary.controller.problem.limits import Limits
from wary.controller.service import inbox as inbox_module
from wary.controller.service.control import Controller
from wary.controller.service.inbox import ARM_SETTLE, Inbox
from wary.controller.service.settings import ServiceSettings
from wary.controller.skill import DMP
from wary.controller.wire import codec
from wary.obstacle_classes.catalogue import load_catalogue

from tests.support.fake_session import Sample

FRAME = "PSM1_base"


def _pose(p, stamp):
    return Sample(codec.encode_pose_stamped(codec.PoseStamped(np.asarray(p, float), stamp=stamp, frame_id=FRAME)))


def _state(stamp, state="ENABLED"):
    return Sample(codec.encode_operating_state(codec.OperatingState(state, True, False, stamp, "")))


def _reach_model() -> Model:
    """A 3-D minimum-jerk reach below the RCM, no learned classes."""
    t = np.linspace(0.0, 2.0, 201)
    u = 10 * (t / 2) ** 3 - 15 * (t / 2) ** 4 + 6 * (t / 2) ** 5
    x = np.array([0.0, 0.0, -0.15]) + u[:, None] * np.array([0.04, 0.0, 0.0])
    limits = Limits.uniform(3, 3.0, 0.25, [-0.15, -0.15, -0.22], [0.15, 0.15, -0.08])
    return Model(DMP.fit(t, x), 3, 2.0, ControllerSettings(30, 0.02, 10, 1e-6, limits, 1.0, 1e-3), np.full(3, 1e3), {})


class Clock:
    """The inbox's monotonic clock, moved by hand."""

    def __init__(self, t: float = 1000.0):
        self.t = t

    def monotonic(self) -> float:
        return self.t


@pytest.fixture
def clock(monkeypatch):
    c = Clock()
    monkeypatch.setattr(inbox_module, "time", c)
    return c


def test_a_goal_before_the_arm_state_waits_for_it_and_is_then_handed_over(clock):
    inbox = Inbox(FRAME, arm_wait=2.0)
    wall = time.time()
    inbox.on_goal(_pose([0.01, 0.02, -0.15], wall))
    inbox.on_measured_cp(_pose([0.0, 0.0, -0.15], wall))
    clock.t += 0.01
    assert inbox.snapshot(clock.t).goal is None  # no operating_state yet, and one pose is no stream: held
    waiting = inbox.freshness()["goal"]["waiting"]
    assert waiting["waiting_for"] == ["measured_cp", "operating_state"] and waiting["arm_wait_s"] == 2.0
    assert np.allclose(waiting["position"], [0.01, 0.02, -0.15])
    inbox.on_operating_state(_state(wall + 0.01))
    assert inbox.snapshot(clock.t).goal is None
    assert inbox.freshness()["goal"]["waiting"]["waiting_for"] == ["measured_cp"]
    # an arm that stalls after its first pose (warming up) is not yet one to move
    clock.t += 0.5
    assert inbox.snapshot(clock.t).goal is None
    # then poses every 2 ms: the goal is handed over once they have streamed for ARM_SETTLE
    released_after = None
    for k in range(1, 300):
        clock.t += 0.002
        inbox.on_measured_cp(_pose([0.0, 0.0, -0.15], wall + 0.002 * k))
        if inbox.snapshot(clock.t).goal is not None:
            released_after = 0.002 * (k - 1)
            break
    assert released_after == pytest.approx(ARM_SETTLE, abs=0.003)
    goal = inbox.snapshot(clock.t).goal
    assert np.allclose(goal.position, [0.01, 0.02, -0.15]) and inbox.freshness()["goal"]["waiting"] is None
    # the next goal, with the arm known, is handed over at once
    inbox.on_goal(_pose([0.02, 0.02, -0.15], wall + 1))
    assert inbox.snapshot(clock.t).goal.seq == goal.seq + 1


def test_after_arm_wait_the_goal_is_handed_over_and_rejected_with_the_missing_input(clock):
    inbox = Inbox(FRAME, arm_wait=0.5)
    wall = time.time()
    inbox.on_goal(_pose([0.01, 0.0, -0.15], wall))
    arrival = clock.t
    for k in range(250):  # a steady arm without an operating_state
        clock.t = arrival + 0.002 * k
        inbox.on_measured_cp(_pose([0.0, 0.0, -0.15], wall + 0.002 * k))
        assert inbox.snapshot(clock.t).goal is None
    clock.t = arrival + 0.5
    inbox.on_measured_cp(_pose([0.0, 0.0, -0.15], wall + 0.5))
    goal = inbox.snapshot(clock.t).goal
    assert goal is not None
    assert inbox.snapshot(clock.t).arm is None
    # the controller rejects it with the reason it always gives
    ctl = Controller(_reach_model(), load_catalogue(), ServiceSettings())
    inp = inbox.snapshot(arrival + 0.5)
    ctl.tick(inp, inp.pose.arrival + 0.001)
    assert ctl.state == "stopped" and ctl.reason == "goal rejected: no operating_state received yet"


def test_without_a_time_every_goal_is_handed_over_at_once():
    inbox = Inbox(FRAME)
    inbox.on_goal(_pose([0.01, 0.0, -0.15], time.time()))
    assert inbox.snapshot().goal is not None


def test_the_answer_to_the_start_up_query_is_used_once_and_never_counted_as_a_drop(clock):
    inbox = Inbox(FRAME)
    wall = time.time()
    inbox.on_operating_state_answer(_state(wall + 0.5, "ENABLED"))  # answered now, stamped later than ...
    assert inbox.snapshot(clock.t).arm.state == "ENABLED"
    inbox.on_operating_state(_state(wall, "PAUSED"))  # ... a publication that crossed it: still accepted
    inbox.on_operating_state_answer(_state(wall + 0.6, "ENABLED"))  # a late answer: the stream has the say
    assert inbox.snapshot(clock.t).arm.state == "PAUSED"
    assert inbox.dropped.snapshot()["operating_state"] == 0
    inbox.on_operating_state_answer(Sample(b"\x00\x01\x00\x00garbage"))
    assert inbox.dropped.snapshot()["operating_state"] == 1


def test_the_simulator_answers_a_query_for_its_operating_state():
    from wary.sim.node import SimConfig, SimNode

    from tests.support.fake_session import FakeSession

    session = FakeSession()
    node = SimNode(SimConfig(enabled=True), session=session)
    try:
        replies = []

        class Query:
            key_expr = "PSM1/operating_state"

            def reply(self, key, payload):
                replies.append((key, payload))

        before = time.time()
        session.queryables["PSM1/operating_state"].callback(Query())
        (key, payload), = replies
        msg = codec.decode_operating_state(payload)
        assert key == "PSM1/operating_state" and (msg.state, msg.is_homed, msg.is_busy) == ("ENABLED", True, False)
        assert msg.stamp >= before  # the state now, not a cached one
    finally:
        node.close()
    assert "PSM1/operating_state" in session.undeclared


def test_once_the_arm_was_there_a_goal_passes_at_once_even_while_its_stream_is_stale(clock):
    inbox = Inbox(FRAME, arm_wait=2.0)
    wall = time.time()
    inbox.on_operating_state(_state(wall))
    for k in range(150):
        clock.t += 0.002
        inbox.on_measured_cp(_pose([0.0, 0.0, -0.15], wall + 0.002 * k))
        inbox.snapshot(clock.t)  # the loop's ticks
    clock.t += 1.0  # the arm falls silent before the first goal (a router down)
    inbox.on_goal(_pose([0.01, 0.0, -0.15], wall + 1))
    assert inbox.snapshot(clock.t).goal is not None  # start-up is over: the controller says "arm state stale"
    inbox.on_goal(_pose([0.02, 0.0, -0.15], wall + 2))
    assert inbox.snapshot(clock.t).goal.seq == 2 and inbox.freshness()["goal"]["waiting"] is None
