"""The control step for a 3-D model with built-in, shape-aware classes (terms linearised each tick, shaft checked)."""

from __future__ import annotations

import bisect

import numpy as np
import pytest
from wary.controller.model.files import read_model, write_model
from wary.controller.model.types import ControllerSettings, Model
from wary.controller.obstacles.terms import HorizonObstacles, SceneObstacle
from wary.controller.problem.limits import Limits
from wary.controller.service.control import Controller
from wary.controller.service.inputs import ArmSample, DetectionsSample, GoalSample, Inputs, PoseSample
from wary.controller.service.settings import ServiceSettings
from wary.controller.service.states import HOLDING, STOPPED
from wary.controller.skill import DMP
from wary.controller.wire.codec import Detection
from wary.obstacle_classes.catalogue import load_catalogue


@pytest.fixture(scope="module")
def spatial_model_dir(tmp_path_factory):
    """A 3-D reach below the RCM: a minimum-jerk line, no learned classes (the built-ins apply).

    The weights are those the built-in classes are tuned for (Q = 1000 I, Qv = I, Ra = 1e-3 I).
    """
    t = np.linspace(0.0, 3.0, 301)
    s = 10 * (t / 3) ** 3 - 15 * (t / 3) ** 4 + 6 * (t / 3) ** 5
    a, b = np.array([-0.02, -0.12, -0.14]), np.array([0.12, 0.08, -0.16])
    x = a + s[:, None] * (b - a)
    limits = Limits.uniform(3, 3.0, 0.25, [-0.15, -0.15, -0.22], [0.15, 0.15, -0.08])
    settings = ControllerSettings(30, 0.02, 10, 1e-6, limits, 1.0, 1e-3)
    model = Model(DMP.fit(t, x), 3, 3.0, settings, np.full(3, 1e3), {})
    out = tmp_path_factory.mktemp("spatial_model")
    write_model(out, model)
    return out


@pytest.mark.slow  # needs the 3-D example learned (44-60 s; tests/test_spatial_example.py): make test-all; 3-D
# shape-aware terms in the MPC are tests/test_shape_aware_mpc.py, the shaft in the solver tests/test_shaft_in_solver.py
def test_a_sphere_on_a_spatial_path_is_avoided_with_shape_aware_terms(spatial_model_dir):
    model = read_model(spatial_model_dir)
    catalogue = load_catalogue(spatial_model_dir)
    ctl = Controller(model, catalogue, ServiceSettings())
    start, goal = np.array([-0.02, -0.12, -0.14]), np.array([0.12, 0.08, -0.16])
    # the built-in cat (a 15 mm sphere, surface feature) just below the middle of the path, away from
    # below the RCM (the shaft has no reward term of its own; it is only checked)
    cat = 0.5 * (start + goal) + np.array([0.0, 0.0, -0.01])
    dets = DetectionsSample((Detection("cat", cat, np.zeros(3), id="c"),), 0.0, 1)
    times, points = [-1e9], [start]
    arm = ArmSample("ENABLED", True, False, 0.0)
    goal_msg = GoalSample(goal, 0.0, 1)
    t, path, commands = 1.0, [], []
    for k in range(4000):
        t += 0.002
        pos = points[bisect.bisect_right(times, t - 0.003) - 1]
        cmd = ctl.tick(Inputs(PoseSample(pos, np.array([0, 0, 0, 1.0]), t, t, k), arm, dets, goal_msg), t)
        if cmd is not None:
            times.append(t)
            points.append(cmd.position)
            commands.append(cmd.position)
        path.append(pos)
        if ctl.state in (HOLDING, STOPPED):
            break
    assert ctl.state == HOLDING, ctl.reason
    assert not ctl.tracker.static  # the sphere's surface feature is linearised every tick
    path = np.array(path)
    assert np.linalg.norm(path[-1] - goal) < 1e-3
    # the tip and the shaft (RCM -> tip) stay clear of the sphere plus its margin
    world = HorizonObstacles([SceneObstacle("cat", cat)], catalogue, 3, len(path) - 1)
    check = world.check(path)
    assert not check.collides, check
    assert float(np.min(np.linalg.norm(path - cat, axis=1))) > 0.015 + 0.010 + 0.004
    v = np.diff(np.array(commands), axis=0) / 0.002
    assert np.all(np.abs(v) <= model.settings.limits.vel + 1e-6)
