"""Measurements handed over late stop no motion; a held arm still does (pipeline.TRACKING_ERROR_TIME).

On a loaded 2-core machine a receiving thread can go unscheduled for tens of ms; the samples it then
hands over show the arm as it was when they were sent. Judged by their arrival they look ``speed *
delay`` behind the commands: at 120 mm/s a 45 ms delay is 5.4 mm, past the 5 mm budget, and a single
such sample stopped ``wary demo`` on a CI run although the arm followed. A tracking error now has to
last ``TRACKING_ERROR_TIME``; the delay is not taken from the stamps, whose clock may step.
"""

from __future__ import annotations

import numpy as np
import pytest
from wary.controller.service.inputs import PoseSample
from wary.controller.service.pipeline import TRACKING_ERROR_TIME
from wary.controller.service.states import HOLDING, STOPPED

from tests.support.control_loop import PERIOD, Q_ID, Loop


def _late_for_a_while(loop: Loop, late: float, ticks: int, *, stamp_shift: float = 0.0) -> None:
    """``ticks`` ticks in which each measurement arrives ``late`` s after it was sent (stamped ``stamp_shift``
    s off the sender's true time)."""
    for _ in range(ticks):
        loop.t += PERIOD
        loop.seq += 1
        sent = loop.t - late
        loop.last_pose = PoseSample(loop.arm.at(sent), Q_ID, sent + stamp_shift, loop.t + 2e-4, loop.seq)
        now = loop.t + 4e-4
        cmd = loop.ctl.tick(loop.inputs(), now)
        if cmd is not None:
            loop.arm.command(now + 2e-4, cmd.position)
        loop.path.append(loop.frame.to_task(loop.last_pose.position))


def _at_full_speed(planar_model_dir) -> Loop:
    loop = Loop(planar_model_dir, [0.0, 0.0])
    loop.send_goal([0.15, 0.1])
    loop.run(1.2)  # the fastest part of the motion
    speed = np.linalg.norm(loop.path[-1] - loop.path[-2]) / PERIOD
    assert speed * 0.045 > loop.ctl.settings.max_tracking_error  # the delay alone is past the budget
    return loop


@pytest.mark.parametrize("ticks", [1, 3, 6])
def test_a_late_backlog_at_full_speed_does_not_stop_the_motion(planar_model_dir, ticks):
    # a backlog of 1-6 samples (2-12 ms of them) handed over 45 ms late, then the stream on time again
    loop = _at_full_speed(planar_model_dir)
    _late_for_a_while(loop, 0.045, ticks)
    loop.run(8.0, loop.until_state(HOLDING, STOPPED))
    assert loop.ctl.state == HOLDING, loop.ctl.reason
    assert np.linalg.norm(loop.path[-1] - np.array([0.15, 0.1])) < 0.002


def test_without_the_persistence_one_late_sample_stops_it(planar_model_dir, monkeypatch):
    # the behaviour before: the first sample beyond the budget stopped the motion
    from wary.controller.service import pipeline

    monkeypatch.setattr(pipeline, "TRACKING_ERROR_TIME", 0.0)
    loop = _at_full_speed(planar_model_dir)
    _late_for_a_while(loop, 0.045, 1)
    assert loop.ctl.state == STOPPED and loop.ctl.reason.startswith("tracking error"), loop.ctl.reason


def test_a_stamp_shift_changes_nothing(planar_model_dir):
    # the sender's clock 40 ms behind (a step below the jump threshold): the estimate never reads stamps
    loop = _at_full_speed(planar_model_dir)
    _late_for_a_while(loop, 0.0, 400, stamp_shift=-0.040)
    loop.run(8.0, loop.until_state(HOLDING, STOPPED))
    assert loop.ctl.state == HOLDING, loop.ctl.reason


def test_a_held_arm_is_still_stopped_within_the_persistence_and_a_few_ticks(planar_model_dir):
    loop = _at_full_speed(planar_model_dir)
    loop.arm.blocked = True
    t_block = loop.t
    loop.run(1.0, loop.until_state(STOPPED))
    assert loop.ctl.state == STOPPED and "tracking error" in loop.ctl.reason, loop.ctl.reason
    # the innovation grows at the command's speed: past 5 mm in ~40 ms at 120 mm/s, then the persistence
    assert loop.t - t_block <= 0.1 + TRACKING_ERROR_TIME, loop.t - t_block
