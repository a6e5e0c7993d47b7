"""Which obstacles claim a goal (obstacles/claims.py): keep-outs (tip, shaft, margin) refuse it, reaches say it."""

from __future__ import annotations

import numpy as np
import pytest
from wary.controller.obstacles.claims import goal_claims, refusal
from wary.controller.obstacles.terms import HorizonObstacles, SceneObstacle
from wary.controller.problem.arrival import kept_distance
from wary.controller.tasks.sweep.classes import CLASS_DIR
from wary.obstacle_classes.catalogue import load_catalogue

Q2 = 1000.0 * np.eye(2)  # the built-in classes are tuned for Q = 1000 I
Q3 = 1000.0 * np.eye(3)


def above(goal, dy):
    """The point ``dy`` m from ``goal`` (2,) along +y."""
    return goal + np.array([0.0, dy])


def horizon(obstacles, dim=2, class_dirs=()):
    h = HorizonObstacles([SceneObstacle(c, np.asarray(p, float)) for c, p in obstacles],
                         load_catalogue(class_dirs=class_dirs), dim, 10)
    h.orient(np.linspace(np.zeros(dim), np.r_[0.2, np.zeros(dim - 1)], 50))
    return h


def test_planar_cat_far_within_reach_inside_keep_out():
    goal = np.array([0.2, 0.0])
    cat = horizon([("cat", [0.2, 0.0])])
    kept = kept_distance(cat.weight, cat.precision, Q2, np.array([[0.0, 1.0]]))[0]
    assert kept == pytest.approx(0.03 * np.sqrt(np.log(15.0 / (1000.0 * 0.03**2))))  # about 50 mm
    r = 0.015  # the built-in cat: a 15 mm sphere, its term on the surface feature (distances from the surface)
    assert goal_claims(horizon([("cat", above(goal, r + kept + 0.002))]), goal, Q2) == []
    [reach] = goal_claims(horizon([("cat", above(goal, r + 0.04))]), goal, Q2)
    assert not reach.keepout and reach.distance == pytest.approx(0.04) and reach.kept == pytest.approx(kept, rel=1e-6)
    assert refusal([reach]) == ""
    # keep-out: 15 mm sphere + 10 mm margin + 4 mm tip = 29 mm from the centre
    [edge] = goal_claims(horizon([("cat", above(goal, 0.0295))]), goal, Q2)
    assert not edge.keepout
    [inside] = goal_claims(horizon([("cat", above(goal, 0.0285))]), goal, Q2)
    assert inside.keepout == "tip" and inside.surface == pytest.approx(0.0135)
    assert inside.needed == pytest.approx(0.014)
    why = refusal([inside])
    assert why.startswith("the goal is inside the keep-out of 'cat': 13.5 mm from its surface, where the collision "
                          "check needs 14.0 mm")
    [deep] = goal_claims(horizon([("cat", above(goal, 0.01))]), goal, Q2)
    assert "inside it, 5.0 mm from its surface" in deep.describe()


def test_a_label_is_named_with_its_class():
    [c] = goal_claims(horizon([("lynx", [0.2, 0.04])]), np.array([0.2, 0.0]), Q2)
    assert "'lynx' (class cat)" in c.describe()  # unknown labels get the default class


def test_the_shaft_of_a_3d_tool_can_claim_the_goal():
    goal = np.array([0.02, 0.0, -0.15])
    on_shaft = goal * 0.5  # on the line from the goal back to the remote centre of motion (the origin)
    [c] = goal_claims(horizon([("cat", on_shaft)], dim=3), goal, Q3)  # 75 mm above the tip: only the shaft
    assert c.keepout == "shaft" and "shaft" in refusal([c])
    beside = on_shaft + np.array([0.0, 0.05, 0.0])
    assert all(not k.keepout for k in goal_claims(horizon([("cat", beside)], dim=3), goal, Q3))


def test_touchable_and_attracting_classes_claim_no_goal(tmp_path):
    goal = np.array([0.13, 0.0])
    # the sweep's crumb: left out of the collision check, and attracting (a negative weight; its reward is
    # learned, so a folder after the task's supplies one, as a model does)
    learned = tmp_path / "learned"
    learned.mkdir()
    (learned / "crumb.yaml").write_text("name: crumb\nplugin: gaussian\nparameters:\n  weight: -24.0\n"
                                        "  covariance: [[0.00078, 0.0], [0.0, 0.00078]]\n  frame: path\n")
    h = horizon([("crumb", goal)], class_dirs=(CLASS_DIR, learned))
    assert h.weight[0] < 0 and not h.world.checked[0]
    assert goal_claims(h, goal, Q2) == []


def test_a_keepout_term_refuses_a_goal_inside_its_margin(tmp_path):
    d = tmp_path / "classes"
    d.mkdir()
    (d / "cone.yaml").write_text("name: cone\nplugin: keepout\nparameters: {weight: 100.0, margin: 0.03}\n"
                                 "feature: centre\n")
    goal = np.array([0.2, 0.0])
    [c] = goal_claims(horizon([("cone", above(goal, 0.02))], class_dirs=(d,)), goal, Q2)
    assert c.keepout in ("tip", "margin")
    [m] = goal_claims(horizon([("cone", above(goal, 0.025))], class_dirs=(d,)), goal, Q2)
    assert m.keepout == "margin" and "keep-out margin of 'cone'" in m.describe()
    assert goal_claims(horizon([("cone", above(goal, 0.035))], class_dirs=(d,)), goal, Q2) == []
