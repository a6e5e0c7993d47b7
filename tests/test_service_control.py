"""The pure control step in closed loop with an ideal arm (no Zenoh): reaching, distances, every stop."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from wary.controller.formats.scene import load_scene
from wary.controller.model.files import read_model
from wary.controller.planning.plan import plan
from wary.controller.service.control import Controller
from wary.controller.service.goals import nominal_duration
from wary.controller.service.inputs import ArmSample
from wary.controller.service.states import HOLDING, MOVING, STOPPED
from wary.controller.wire.codec import Detection

from tests.support.control_loop import PERIOD, IdealArm, Loop, scene_detections
from tests.support.paths import SCENES


@pytest.fixture(scope="module")
def cat_chair():
    return load_scene(SCENES / "cat_chair.yaml")


def assert_within_limits(commands, limits):
    t = np.array([c[0] for c in commands])
    p = np.array([c[1] for c in commands])
    h = np.diff(t)
    v = np.diff(p, axis=0) / h[:, None]
    a = np.diff(v, axis=0) / h[1:, None]
    assert np.all(np.abs(v) <= limits.vel + 1e-6)
    assert np.all(np.abs(a) <= limits.acc * (1 + 1e-6) + 1e-6)
    assert np.all(p >= limits.lower - 1e-9) and np.all(p <= limits.upper + 1e-9)


def test_reaches_the_goal_keeping_the_planned_distance_per_class(planar_model_dir, cat_chair):
    loop = Loop(planar_model_dir, cat_chair.start)
    loop.set_detections(scene_detections(cat_chair, loop.frame))
    loop.send_goal(cat_chair.goal)
    loop.run(12.0, loop.until_state(HOLDING, STOPPED))
    assert loop.ctl.state == HOLDING, loop.ctl.reason
    assert np.linalg.norm(loop.path[-1] - np.array(cat_chair.goal)) < loop.ctl.settings.goal_tolerance
    start, goal = np.array(cat_chair.start), np.array(cat_chair.goal)
    duration = nominal_duration(loop.model, start, goal, 0.5)
    predicted = plan(loop.model, cat_chair.model_copy(update={"duration": duration}), loop.catalogue)
    for o, planned in zip(cat_chair.obstacles, predicted.clearances, strict=True):
        assert loop.min_distance(o.position) == pytest.approx(planned, rel=0.05), o.class_name
    assert_within_limits(loop.commands, loop.model.settings.limits)
    status = loop.ctl.status()
    json.dumps(status, allow_nan=False)
    assert status["state"] == "holding" and status["time_to_goal_s"] == pytest.approx(duration, abs=0.5)
    assert {o["class"] for o in status["obstacles"]} == {"cat", "chair"}
    for o in status["obstacles"]:
        assert o["min_distance_m"] == pytest.approx(loop.min_distance(loop.frame.to_task(o["position"])), abs=1e-9)


def test_stale_arm_stops_streaming_and_a_new_goal_works_again(planar_model_dir):
    loop = Loop(planar_model_dir, [0.0, 0.0])
    loop.send_goal([0.15, 0.1])
    loop.run(0.6)
    assert loop.ctl.state == MOVING
    loop.fresh = False  # measured_cp stops arriving
    t_silent = loop.t
    loop.run(0.5, loop.until_state(STOPPED))
    assert loop.ctl.state == STOPPED and "stale" in loop.ctl.reason
    last_command = loop.commands[-1][0]
    assert last_command - t_silent <= loop.ctl.settings.stale_after + 2 * PERIOD
    loop.run(0.2)
    assert loop.commands[-1][0] == last_command  # nothing more was sent
    loop.fresh = True
    loop.run(0.1)
    assert loop.ctl.state == STOPPED  # the old goal is gone: no motion without a new goal
    loop.send_goal([0.15, 0.1])
    loop.run(8.0, loop.until_state(HOLDING))
    assert loop.ctl.state == HOLDING


def test_an_arm_that_is_disabled_or_busy_stops_the_motion(planar_model_dir):
    loop = Loop(planar_model_dir, [0.0, 0.0])
    loop.send_goal([0.1, 0.05])
    loop.run(0.3)
    loop.arm_state = ArmSample("DISABLED", True, False, loop.t)
    loop.step()
    assert loop.ctl.state == STOPPED and loop.ctl.reason == "arm is DISABLED"
    loop.arm_state = ArmSample("ENABLED", True, True, loop.t)
    loop.send_goal([0.1, 0.05])
    loop.step()
    assert loop.ctl.state == STOPPED and "busy" in loop.ctl.reason


def test_unknown_label_is_handled_as_the_default_class(planar_model_dir, cat_chair):
    loop = Loop(planar_model_dir, cat_chair.start)
    dog = cat_chair.model_copy(update={"obstacles": (cat_chair.obstacles[0].model_copy(update={"class_name": "dog"}),)})
    loop.set_detections(scene_detections(dog, loop.frame))
    loop.send_goal(dog.goal)
    loop.run(12.0, loop.until_state(HOLDING, STOPPED))
    assert loop.ctl.state == HOLDING, loop.ctl.reason
    (o,) = loop.ctl.status()["obstacles"]
    default = loop.catalogue.default_name
    assert o["label"] == "dog" and o["class"] == default == "cat"
    duration = nominal_duration(loop.model, np.array(dog.start), np.array(dog.goal), 0.5)
    as_cat = plan(loop.model, cat_chair.model_copy(update={"duration": duration, "obstacles": dog.obstacles[:1]}),
                  loop.catalogue)
    assert loop.min_distance(dog.obstacles[0].position) == pytest.approx(as_cat.clearances[0], rel=0.05)


def test_an_obstacle_that_appears_mid_motion_is_avoided(planar_model_dir, cat_chair):
    loop = Loop(planar_model_dir, cat_chair.start)
    loop.send_goal(cat_chair.goal)
    nominal = None
    loop.run(1.0)
    nominal = loop.ctl.motion.nominal
    ahead = nominal.x[round(2.0 / nominal.t[1])]  # where the nominal will be 1 s from now
    loop.set_detections([Detection("cat", loop.frame.to_base(ahead), np.full(3, 0.01), id="late_cat")])
    loop.run(12.0, loop.until_state(HOLDING))
    assert loop.ctl.state == HOLDING, loop.ctl.reason
    keep_out = 0.015 + 0.010 + 0.004  # cat sphere + safety margin + tool tip
    assert loop.min_distance(ahead) > keep_out
    assert loop.min_distance(ahead) > 0.02  # it went around, not through
    assert_within_limits(loop.commands, loop.model.settings.limits)


def test_a_planned_collision_is_a_protective_stop_that_resumes_when_clear(planar_model_dir):
    loop = Loop(planar_model_dir, [0.0, 0.0])
    goal = np.array([0.15, 0.1])
    loop.send_goal(goal)
    loop.run(1.0)
    here = loop.path[-1]
    ahead = here + 0.012 * (goal - here) / np.linalg.norm(goal - here)
    # a chair right in front of the tool: the planar examples' chair is a 1 cm-radius leg, so its
    # keep-out (leg + 3 mm margin + 4 mm tip = 17 mm from its centre) reaches past the tool, and no
    # plan from here can be clear
    big = Detection("chair", loop.frame.to_base(ahead), np.full(3, 0.05), id="chair_0")
    loop.set_detections([big])
    loop.step()
    assert loop.ctl.state == STOPPED and "protective stop" in loop.ctl.reason and "'chair'" in loop.ctl.reason
    loop.run(0.1, lambda lp: not lp.ctl.status()["braking"])  # a controlled stop first (test_service_brake.py)
    held = len(loop.commands)
    loop.run(0.3)
    assert len(loop.commands) == held and loop.ctl.state == STOPPED  # holds while the plan collides
    away = Detection("chair", loop.frame.to_base(ahead + np.array([0.0, 0.1])), np.full(3, 0.05), id="chair_0")
    loop.set_detections([away])
    loop.run(10.0, loop.until_state(HOLDING))
    assert loop.ctl.state == HOLDING and loop.ctl.counts["pauses"] == 1
    assert_within_limits(loop.commands[held:], loop.model.settings.limits)


def test_malformed_perception_pauses_until_a_valid_message(planar_model_dir):
    loop = Loop(planar_model_dir, [0.0, 0.0])
    loop.send_goal([0.1, 0.05])
    loop.run(0.4)
    loop.perception_ok = False
    loop.step()
    assert loop.ctl.state == STOPPED and "scene/obstacles" in loop.ctl.reason
    loop.run(0.1, lambda lp: not lp.ctl.status()["braking"])  # a controlled stop first
    n = len(loop.commands)
    loop.run(0.1)
    assert len(loop.commands) == n
    loop.perception_ok = True
    loop.run(8.0, loop.until_state(HOLDING))
    assert loop.ctl.state == HOLDING


@pytest.mark.parametrize(("goal", "z", "start_z", "arm", "why"), [
    ([0.1, 0.05], -0.14, None, None, "goal is 10.0 mm off the task plane"),
    ([0.5, 0.05], None, None, None, "outside the model's workspace"),
    ([0.1, 0.05], None, -0.12, None, "the tool is 30.0 mm off the task plane"),
    ([0.1, 0.05], None, None, ArmSample("ENABLED", False, False, 0.0), "arm is not homed"),
])
def test_bad_goals_are_rejected_with_the_reason(planar_model_dir, goal, z, start_z, arm, why):
    loop = Loop(planar_model_dir, [0.0, 0.0])
    if start_z is not None:
        loop.arm.points[0] = loop.frame.to_base(np.zeros(2), start_z)
    if arm is not None:
        loop.arm_state = arm
    loop.send_goal(goal, z)
    loop.run(0.05)
    assert loop.ctl.state == STOPPED and loop.ctl.reason.startswith("goal rejected") and why in loop.ctl.reason
    assert not loop.commands


def test_a_stalled_loop_restarts_from_rest_and_a_blocked_arm_is_a_tracking_error(planar_model_dir):
    loop = Loop(planar_model_dir, [0.0, 0.0])
    loop.send_goal([0.15, 0.1])
    loop.run(1.0)
    loop.t += 0.06  # 60 ms without a tick (the arm holds at the last setpoint)
    loop.run(8.0, loop.until_state(HOLDING, STOPPED))
    assert loop.ctl.state == HOLDING and loop.ctl.counts["restarts"] == 1
    loop.send_goal([0.0, 0.0])
    loop.run(1.0)
    loop.arm.blocked = True  # the arm stops following
    loop.run(1.0, loop.until_state(STOPPED))
    assert loop.ctl.state == STOPPED and "tracking error" in loop.ctl.reason


def near_goal(loop, goal, offset, label="cat"):
    return Detection(label, loop.frame.to_base(goal + np.asarray(offset)), np.full(3, 0.01), id=f"{label}_0")


def test_an_obstacle_near_the_goal_no_longer_holds_the_tool_short_of_it(planar_model_dir):
    # 45 mm from the goal: outside the cat's keep-out (15 mm sphere + 10 mm margin + 4 mm tip) and
    # at about the distance its class keeps; before the arrival fade this settled short ("settled ...")
    loop = Loop(planar_model_dir, [0.0, 0.0])
    goal = np.array([0.15, 0.1])
    loop.set_detections([near_goal(loop, goal, [0.0, 0.045])])
    loop.send_goal(goal)
    loop.run(8.0, loop.until_state(HOLDING, STOPPED))
    assert loop.ctl.state == HOLDING, loop.ctl.reason
    assert np.linalg.norm(loop.path[-1] - goal) <= loop.ctl.settings.goal_tolerance
    assert loop.ctl.status()["time_to_goal_s"] is not None


def test_a_goal_inside_an_obstacles_reach_is_reached_and_said(planar_model_dir):
    loop = Loop(planar_model_dir, [0.0, 0.0])
    goal = np.array([0.15, 0.1])
    loop.set_detections([near_goal(loop, goal, [0.0, 0.035])])
    loop.send_goal(goal)
    loop.run(0.1)
    claims = loop.ctl.status()["goal_within_reach"]
    assert loop.ctl.state == MOVING and len(claims) == 1, (loop.ctl.state, loop.ctl.reason)
    assert claims[0]["class"] == "cat" and claims[0]["distance_m"] == pytest.approx(0.035, abs=1e-6)
    assert claims[0]["kept_m"] > 0.035  # the cat keeps about 41 mm
    loop.run(8.0, loop.until_state(HOLDING, STOPPED))
    assert loop.ctl.state == HOLDING, loop.ctl.reason
    assert np.linalg.norm(loop.path[-1] - goal) <= loop.ctl.settings.goal_tolerance
    assert loop.ctl.status()["goal_within_reach"] == claims  # still shown after the arrival


def test_a_goal_inside_an_obstacles_keep_out_is_rejected_up_front(planar_model_dir):
    loop = Loop(planar_model_dir, [0.0, 0.0])
    goal = np.array([0.15, 0.1])
    loop.set_detections([near_goal(loop, goal, [0.0, 0.02])])
    loop.send_goal(goal)
    loop.run(0.05)
    assert loop.ctl.state == STOPPED and loop.ctl.reason.startswith("goal rejected: the goal is inside the keep-out")
    assert "'cat'" in loop.ctl.reason and loop.ctl.counts["rejected"] == 1
    assert not loop.commands


def test_an_obstacle_moving_onto_the_goal_stops_the_motion_with_the_reason(planar_model_dir):
    loop = Loop(planar_model_dir, [0.0, 0.0])
    goal = np.array([0.15, 0.1])
    loop.set_detections([near_goal(loop, goal, [0.0, 0.08])])
    loop.send_goal(goal)
    loop.run(1.0)
    assert loop.ctl.state == MOVING and loop.commands
    loop.set_detections([near_goal(loop, goal, [0.0, 0.01])])
    loop.run(0.05)
    assert loop.ctl.state == STOPPED and loop.ctl.reason.startswith("goal claimed: the goal is inside the keep-out")
    assert loop.ctl.motion is None and loop.ctl.stream is None


def test_a_threaded_planner_keeps_ticks_short_and_the_latest_goal_wins(planar_model_dir):
    import time

    from wary.controller.service.planner import RolloutRequest, ThreadPlanner

    model = read_model(planar_model_dir)
    planner = ThreadPlanner(model.skill)
    try:
        loop = Loop(planar_model_dir, [0.0, 0.0])
        loop.ctl = Controller(loop.model, loop.catalogue, loop.ctl.settings, planner=planner)
        loop.send_goal([0.15, 0.1])
        t = time.perf_counter()
        loop.step()
        assert time.perf_counter() - t < 0.05  # the rollout is not in the tick
        assert loop.ctl.state == MOVING and loop.ctl.pending is not None and not loop.commands
        for _ in range(200):  # wait (wall clock) for the worker, ticking meanwhile
            if loop.ctl.pending is None:
                break
            time.sleep(0.005)
            loop.step()
        assert loop.ctl.pending is None and loop.ctl.motion is not None
        loop.run(8.0, loop.until_state(HOLDING, STOPPED))
        assert loop.ctl.state == HOLDING, loop.ctl.reason
        for key in (1, 2):  # a second request before the first is collected supersedes it
            planner.request(RolloutRequest(key, np.zeros(2), np.array([0.1, 0.05 * key]), 1.0, 0.02))
        assert wait_for(lambda: planner._pending is None and planner._done is not None)
        key, rollout = planner.poll()
        assert key == 2 and np.allclose(rollout.x[-1], [0.1, 0.1], atol=1e-3)
    finally:
        planner.close()


def wait_for(predicate, timeout: float = 5.0) -> bool:
    import time

    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.005)
    return predicate()


class WobblingArm(IdealArm):
    """An :class:`IdealArm` whose measured position wobbles by ``amplitude`` m at ``hz`` (a loose joint)."""

    def __init__(self, start, amplitude: float = 0.002, hz: float = 2.0):
        super().__init__(start)
        self.amplitude, self.hz = amplitude, hz

    def at(self, t: float) -> np.ndarray:
        return super().at(t) + np.array([self.amplitude * np.sin(2 * np.pi * self.hz * t), 0.0, 0.0])


def test_an_arm_that_never_comes_to_rest_at_the_goal_stops_with_the_failed_test_named(planar_model_dir):
    loop = Loop(planar_model_dir, [0.0, 0.0], settle_timeout=1.0)
    loop.arm = WobblingArm(loop.arm.at(loop.t))
    loop.send_goal([0.1, 0.08])
    loop.run(15.0, loop.until_state(HOLDING, STOPPED))
    assert loop.ctl.state == STOPPED, loop.ctl.reason
    m = re.fullmatch(r"did not settle at the goal within 1\.0 s after the nominal motion: ([0-9.]+) mm away "
                     r"\(command ([0-9.]+) mm away, plan speed ([0-9.]+) mm/s\)", loop.ctl.reason)
    assert m is not None, loop.ctl.reason
    assert float(m[2]) > 1.0 or float(m[3]) > 2.0  # one of the arrival tests failed, and it says which
