"""The control step's documented state per fault (no Zenoh): an arm clock jump, an arm or a
perception stream in doubt, a model directory that changes while the controller runs.

The closed loop is :class:`tests.test_service_control.Loop` (an ideal delayed arm on a simulated
clock) with the extra inputs the inbox gives (see :mod:`wary.controller.service.inbox`).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from wary.controller.service.goals import nominal_duration
from wary.controller.service.inputs import ClockJumpEvent, Inputs
from wary.controller.service.states import HOLDING, IDLE, MOVING, STOPPED

from tests.support.control_loop import SCENES, Loop, scene_detections


class FaultLoop(Loop):
    """:class:`Loop` with ``arm_doubt``, ``perception_problem`` and ``clock_jump`` inputs."""

    def __init__(self, *args, **kw):
        super().__init__(*args, **kw)
        self.arm_doubt = ""
        self.perception_problem = ""
        self.clock_jump: ClockJumpEvent | None = None

    def jump(self, offset: float) -> None:
        seq = 1 if self.clock_jump is None else self.clock_jump.seq + 1
        self.clock_jump = ClockJumpEvent("PSM1/measured_cp", offset, self.t, seq)

    def inputs(self) -> Inputs:
        return Inputs(self.last_pose, self.arm_state, self.detections, self.goal,
                      self.perception_ok and not self.perception_problem, arm_doubt=self.arm_doubt,
                      perception_problem=self.perception_problem, clock_jump=self.clock_jump)


def test_an_arm_clock_jump_stops_the_motion_and_a_new_goal_reaches(planar_model_dir):
    loop = FaultLoop(planar_model_dir, [0.0, 0.0])
    loop.jump(-3600.0)  # a jump before any goal: counted, nothing else
    loop.run(0.05)
    assert loop.ctl.state == IDLE and loop.ctl.counts["clock_jumps"] == 1
    loop.send_goal([0.15, 0.1])
    loop.run(0.6)
    assert loop.ctl.state == MOVING
    loop.jump(+3600.0)
    n = len(loop.commands)
    loop.step()
    assert loop.ctl.state == STOPPED and loop.ctl.reason.startswith("clock jump:"), loop.ctl.reason
    assert "+3600.000 s" in loop.ctl.reason and "a new goal is needed" in loop.ctl.reason
    loop.run(0.2)
    assert len(loop.commands) == n  # nothing sent after the jump
    status = loop.ctl.status()
    assert status["last_clock_jump"] == {"key": "PSM1/measured_cp", "offset_s": 3600.0, "seq": 2}
    assert status["counts"]["clock_jumps"] == 2
    loop.send_goal([0.15, 0.1])
    loop.run(8.0, loop.until_state(HOLDING))
    assert loop.ctl.state == HOLDING, loop.ctl.reason


def test_operating_state_in_doubt_rejects_goals_and_stops_a_motion(planar_model_dir):
    loop = FaultLoop(planar_model_dir, [0.0, 0.0])
    loop.arm_doubt = "PSM1/operating_state in doubt: 1 sample(s) with stamps ..."
    loop.send_goal([0.1, 0.05])
    loop.run(0.05)
    assert loop.ctl.state == STOPPED and loop.ctl.reason == "goal rejected: " + loop.arm_doubt
    assert not loop.commands
    loop.arm_doubt = ""
    loop.send_goal([0.1, 0.05])
    loop.run(0.4)
    assert loop.ctl.state == MOVING
    loop.arm_doubt = "PSM1/operating_state in doubt: x"
    loop.step()
    assert loop.ctl.state == STOPPED and loop.ctl.reason == loop.arm_doubt


def test_perception_in_doubt_pauses_with_the_reason_and_resumes(planar_model_dir):
    loop = FaultLoop(planar_model_dir, [0.0, 0.0])
    loop.send_goal([0.1, 0.05])
    loop.run(0.4)
    loop.perception_problem = "test/obstacles in doubt: 1 sample(s) with stamps +3600.000 s off"
    loop.step()
    assert loop.ctl.state == STOPPED and loop.ctl.reason == loop.perception_problem
    loop.run(0.1, lambda lp: not lp.ctl.status()["braking"])  # a controlled stop first
    n = len(loop.commands)
    loop.run(0.1)
    assert len(loop.commands) == n
    loop.perception_problem = ""
    loop.run(8.0, loop.until_state(HOLDING))
    assert loop.ctl.state == HOLDING and loop.ctl.counts["pauses"] == 1


def test_a_new_model_is_installed_at_the_next_goal_never_mid_motion(planar_model_dir):
    loop = FaultLoop(planar_model_dir, [0.0, 0.0])
    slower = dataclasses.replace(loop.model, duration=2 * loop.model.duration)
    goal = np.array([0.12, 0.08])
    loop.send_goal(goal)
    loop.run(0.3)
    first = loop.ctl.motion
    loop.ctl.offer_model(slower, loop.catalogue, {"digest": "new"})
    assert loop.ctl.status()["model_pending"] is True
    loop.send_goal(goal + np.array([0.01, 0.0]))  # a goal mid-motion: still the old model
    loop.run(0.1)
    assert loop.ctl.model is loop.model and loop.ctl.model_pending
    mo = loop.ctl.motion
    assert mo is not first  # the new goal's motion, on the old model's timing
    assert mo.duration == pytest.approx(nominal_duration(loop.model, mo.start, mo.goal, 0.5), abs=loop.ctl.dt)
    loop.run(10.0, loop.until_state(HOLDING))
    assert loop.ctl.state == HOLDING and loop.ctl.model is loop.model
    here = loop.path[-1]
    loop.send_goal(np.array([0.0, 0.0]))  # the first goal after the motion: the new model
    loop.run(0.1)
    assert loop.ctl.model is slower and not loop.ctl.model_pending
    assert loop.ctl.counts["model_reloads"] == 1 and loop.ctl.status()["model_loaded"] == {"digest": "new"}
    assert loop.ctl.motion.duration == pytest.approx(nominal_duration(slower, here, np.zeros(2), 0.5),
                                                     abs=loop.ctl.dt)
    loop.run(15.0, loop.until_state(HOLDING, STOPPED))
    assert loop.ctl.state == HOLDING, loop.ctl.reason


def test_a_new_model_takes_the_current_obstacles(planar_model_dir):
    from wary.controller.formats.scene import load_scene

    cat_chair = load_scene(SCENES / "cat_chair.yaml")
    loop = FaultLoop(planar_model_dir, cat_chair.start)
    loop.set_detections(scene_detections(cat_chair, loop.frame))
    loop.run(0.05)
    assert loop.ctl.tracker.count == 2
    loop.ctl.offer_model(loop.model, loop.catalogue, {"digest": "same model, new catalogue"})
    loop.send_goal(cat_chair.goal)
    loop.run(0.05)
    assert loop.ctl.counts["model_reloads"] == 1
    assert loop.ctl.tracker.count == 2  # rebuilt with the obstacles already known
    assert {o["class"] for o in loop.ctl.status()["obstacles"]} == {"cat", "chair"}
