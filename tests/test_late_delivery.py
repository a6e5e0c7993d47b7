"""A measured_cp delivered late is judged at the time it shows the arm, not at its arrival.

On a loaded 2-core machine (or a jittery network) a sample can reach the controller tens of ms after
it was sent. Judged by its arrival it looks ``speed * delay`` behind the commands: at 120 mm/s a 45 ms
delay is 5.4 mm, past the 5 mm tracking-error budget, and the controller stopped an arm that followed
perfectly (a CI run stopped ``wary demo`` so). The inbox gives each sample the stamp filter's excess
(``PoseSample.delay``) and the estimator compares it with the command at ``shown_at``.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from wary.controller.service import inbox as inbox_module
from wary.controller.service.inbox import Inbox
from wary.controller.service.inputs import MAX_DELIVERY_DELAY, PoseSample
from wary.controller.service.states import HOLDING, STOPPED
from wary.controller.wire import codec

from tests.support.control_loop import PERIOD, Q_ID, Loop
from tests.support.fake_session import Sample

FRAME = "PSM1_base"


class Clock:
    """The inbox's monotonic clock, moved by hand."""

    def __init__(self, t: float = 1000.0):
        self.t = t

    def monotonic(self) -> float:
        return self.t


def _pose(p, stamp):
    return Sample(codec.encode_pose_stamped(codec.PoseStamped(np.asarray(p, float), stamp=stamp, frame_id=FRAME)))


def test_the_inbox_gives_each_sample_its_delivery_delay_over_the_streams_best(monkeypatch):
    clock = Clock()
    monkeypatch.setattr(inbox_module, "time", clock)
    inbox = Inbox(FRAME)
    wall = time.time()
    for k in range(200):  # a steady stream: sent every 2 ms, delivered 0.3 ms later
        clock.t = 1000.0 + 0.002 * k + 0.0003
        inbox.on_measured_cp(_pose([0.0, 0.0, -0.15], wall + 0.002 * k))
    pose = inbox.snapshot(clock.t).pose
    assert pose.delay == pytest.approx(0.0, abs=1e-6) and pose.shown_at == pytest.approx(clock.t, abs=1e-9)
    clock.t += 0.040  # the next one is held up 38 ms on the way
    inbox.on_measured_cp(_pose([0.001, 0.0, -0.15], wall + 0.002 * 200))
    pose = inbox.snapshot(clock.t).pose
    assert pose.delay == pytest.approx(0.038, abs=1e-6)
    assert pose.shown_at == pytest.approx(1000.0 + 0.002 * 200 + 0.0003, abs=1e-6)  # when it would have come


def test_the_correction_is_capped_so_that_a_bad_stamp_moves_no_sample_further():
    p = PoseSample(np.zeros(3), Q_ID, 1.0, 10.0, 1, delay=0.4)
    assert p.shown_at == pytest.approx(10.0 - MAX_DELIVERY_DELAY)
    assert PoseSample(np.zeros(3), Q_ID, 1.0, 10.0, 1, delay=-0.01).shown_at == 10.0


def _late_for_a_while(loop: Loop, late: float, *, told: bool, ticks: int = 50) -> None:
    """``ticks`` ticks in which each measurement arrives ``late`` s after it was sent; ``told``: the
    sample carries its delay (as the inbox gives it), else 0 (judged by its arrival)."""
    for _ in range(ticks):
        loop.t += PERIOD
        loop.seq += 1
        sent = loop.t - late
        loop.last_pose = PoseSample(loop.arm.at(sent), Q_ID, sent, loop.t + 2e-4, loop.seq, late if told else 0.0)
        now = loop.t + 4e-4
        cmd = loop.ctl.tick(loop.inputs(), now)
        if cmd is not None:
            loop.arm.command(now + 2e-4, cmd.position)
        loop.path.append(loop.frame.to_task(loop.last_pose.position))


@pytest.mark.parametrize("told", [True, False])
def test_late_samples_at_full_speed_stop_the_arm_only_when_judged_by_their_arrival(planar_model_dir, told):
    loop = Loop(planar_model_dir, [0.0, 0.0])
    loop.send_goal([0.15, 0.1])
    loop.run(1.2)  # the fastest part of the motion
    speed = np.linalg.norm(loop.path[-1] - loop.path[-2]) / PERIOD
    assert speed * 0.045 > loop.ctl.settings.max_tracking_error  # the delay alone would be past the budget
    _late_for_a_while(loop, 0.045, told=told)
    loop.run(8.0, loop.until_state(HOLDING, STOPPED))
    if told:
        assert loop.ctl.state == HOLDING, loop.ctl.reason
        assert np.linalg.norm(loop.path[-1] - np.array([0.15, 0.1])) < 0.002
    else:  # the behaviour before: an arm that followed perfectly, stopped
        assert loop.ctl.state == STOPPED and loop.ctl.reason.startswith("tracking error"), loop.ctl.reason


def test_a_blocked_arm_whose_samples_come_late_is_still_a_tracking_error(planar_model_dir):
    loop = Loop(planar_model_dir, [0.0, 0.0])
    loop.send_goal([0.15, 0.1])
    loop.run(1.0)
    loop.arm.blocked = True
    _late_for_a_while(loop, 0.045, told=True, ticks=200)
    assert loop.ctl.state == STOPPED and "tracking error" in loop.ctl.reason, loop.ctl.reason
