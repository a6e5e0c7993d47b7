"""A controller and an ideal arm ticked on a simulated clock: the service core without processes."""

from __future__ import annotations

import bisect

import numpy as np
from wary.controller.model.files import read_model
from wary.controller.service.control import Controller
from wary.controller.service.inputs import ArmSample, DetectionsSample, GoalSample, Inputs, PoseSample
from wary.controller.service.settings import ServiceSettings
from wary.controller.wire.codec import Detection
from wary.obstacle_classes.catalogue import load_catalogue

from tests.support.paths import SCENES  # noqa: F401  (re-exported for the tests)

ORIGIN = (-0.10, -0.075, -0.15)
PERIOD = 0.002
Q_ID = np.array([0.0, 0.0, 0.0, 1.0])


class IdealArm:
    """Shows each setpoint ``lag`` s after it was sent (a pure delay), sampled every tick."""

    def __init__(self, start: np.ndarray, lag: float = 0.003):
        self.lag = lag
        self.times = [-1e9]
        self.points = [np.asarray(start, float)]
        self.blocked = False

    def command(self, t: float, p: np.ndarray) -> None:
        if not self.blocked:
            self.times.append(t)
            self.points.append(np.asarray(p, float))

    def at(self, t: float) -> np.ndarray:
        return self.points[bisect.bisect_right(self.times, t - self.lag) - 1]


class Loop:
    """A controller and an ideal arm, ticked every 2 ms on a simulated clock."""

    def __init__(self, model_dir, start_task, detections=(), **settings):
        self.model = read_model(model_dir)
        self.catalogue = load_catalogue(model_dir)
        self.ctl = Controller(self.model, self.catalogue, ServiceSettings(plane_origin=ORIGIN, **settings))
        self.frame = self.ctl.frame
        self.arm = IdealArm(self.frame.to_base(np.asarray(start_task, float)))
        self.t = 100.0
        self.seq = 0
        self.arm_state = ArmSample("ENABLED", True, False, self.t)
        self.detections = DetectionsSample(tuple(detections), self.t, 1)
        self.goal: GoalSample | None = None
        self.perception_ok = True
        self.fresh = True  # measured_cp keeps arriving
        self.last_pose: PoseSample | None = None
        self.path: list[np.ndarray] = []
        self.commands: list[tuple[float, np.ndarray]] = []

    def set_detections(self, dets) -> None:
        self.detections = DetectionsSample(tuple(dets), self.t, self.detections.seq + 1)

    def send_goal(self, task_goal, z: float | None = None) -> None:
        g = self.frame.to_base(np.asarray(task_goal, float), z)
        self.goal = GoalSample(g, self.t, 1 if self.goal is None else self.goal.seq + 1)

    def inputs(self) -> Inputs:
        """What the inbox would hand the controller now."""
        return Inputs(self.last_pose, self.arm_state, self.detections, self.goal, self.perception_ok)

    def step(self):
        self.t += PERIOD
        if self.fresh or self.last_pose is None:
            self.seq += 1
            self.last_pose = PoseSample(self.arm.at(self.t), Q_ID, self.t, self.t + 2e-4, self.seq)
        now = self.t + 4e-4
        cmd = self.ctl.tick(self.inputs(), now)
        if cmd is not None:
            self.arm.command(now + 2e-4, cmd.position)
            self.commands.append((now, self.frame.to_task(cmd.position)))
        self.path.append(self.frame.to_task(self.last_pose.position))
        return cmd

    def run(self, seconds: float, until=None) -> None:
        for _ in range(round(seconds / PERIOD)):
            self.step()
            if until is not None and until(self):
                return

    def until_state(self, *states):
        return lambda loop: loop.ctl.state in states

    def min_distance(self, point) -> float:
        return float(np.min(np.linalg.norm(np.array(self.path) - np.asarray(point), axis=1)))


def scene_detections(scene, frame) -> list[Detection]:
    return [Detection(o.class_name, frame.to_base(np.array(o.position)), np.full(3, 0.01), id=f"{o.class_name}_{i}")
            for i, o in enumerate(scene.obstacles)]


