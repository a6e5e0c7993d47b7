"""A class whose term acts on the whole instrument (``instrument: true``): wary plan takes the shaft round a
tall object that the tip passes below, where the same class at the tip leaves the shaft through it."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from pydantic import ValidationError
from wary.controller.formats.scene import Scene
from wary.controller.geometry.collision import CollisionWorld, ToolModel
from wary.controller.model.types import ControllerSettings, Model
from wary.controller.obstacles.terms import HorizonObstacles, SceneObstacle
from wary.controller.planning.plan import plan
from wary.controller.problem.limits import Limits
from wary.controller.problem.reward import KIND_GAUSSIAN, SHAFT_FLAG
from wary.controller.skill import DMP
from wary.obstacle_classes.catalogue import load_catalogue
from wary.obstacle_classes.registry import Registry
from wary.obstacle_classes.schema import ClassSpec

START, GOAL = np.array([-0.02, -0.12, -0.15]), np.array([0.12, 0.08, -0.15])
# a 6 cm pole (8 mm radius) 3 cm above the tip's path, on the shaft's line from the RCM to the path's middle
# (3.6 mm off it, so that the way round is not a tie): the tip passes 2.4 cm below its end, the shaft through it
POLE = 0.6 * 0.5 * (START + GOAL) + np.array([0.003, -0.002, 0.0])
MARGIN = 0.003


def straight_model() -> Model:
    t = np.linspace(0.0, 3.0, 301)
    s = 10 * (t / 3) ** 3 - 15 * (t / 3) ** 4 + 6 * (t / 3) ** 5
    x = START + s[:, None] * (GOAL - START)
    limits = Limits.uniform(3, 3.0, 0.25, [-0.15, -0.15, -0.22], [0.15, 0.15, -0.05])
    return Model(DMP.fit(t, x), 3, 3.0, ControllerSettings(30, 0.02, 10, 1e-6, limits, 1.0, 1e-3), np.full(3, 1e3), {})


def pole_catalogue(root, instrument: bool):
    (root / "obstacle_classes").mkdir(parents=True)
    params = {"weight": 10.0, "covariance": (4e-4 * np.eye(3)).tolist()}
    doc = {"name": "pole", "plugin": "gaussian", "parameters": params,
           "geometry": {"type": "cylinder", "radius": 0.008, "length": 0.06}, "safety_margin": MARGIN,
           "feature": "centre", "instrument": instrument}
    (root / "obstacle_classes" / "pole.yaml").write_text(yaml.safe_dump(doc))
    return load_catalogue(root, registry=Registry())


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    scene = Scene.model_validate({"start": START.tolist(), "goal": GOAL.tolist(),
                                  "obstacles": [{"class": "pole", "position": POLE.tolist()}]})
    out = {}
    for instrument in (True, False):
        cat = pole_catalogue(tmp_path_factory.mktemp(f"instrument_{instrument}"), instrument)
        p = plan(straight_model(), scene, cat)
        shape = cat.resolve("pole").shape(POLE)
        whole = CollisionWorld([shape], np.array([MARGIN]), ToolModel(), 3).check(p.trajectory.p)
        tip = CollisionWorld([shape], np.array([MARGIN]), ToolModel(shaft=False), 3).check(p.trajectory.p)
        out[instrument] = (p, whole, tip)
        print(f"instrument {instrument}: {p.outcome}, clearance of the instrument {1000 * whole.min_clearance:.1f} mm "
              f"({whole.min_part}), of the tip {1000 * tip.min_clearance:.1f} mm")
    return out


def test_the_tip_alone_passes_below_the_pole_and_its_shaft_goes_through_it(plans):
    p, whole, tip = plans[False]
    assert p.outcome == "arrived" and tip.min_clearance > 0.015  # the tip's path is clear by far
    assert whole.collides and whole.min_part == "shaft"  # the FCL check would stop this plan


def test_with_the_instrument_term_the_shaft_keeps_the_class_margin_and_the_goal_is_reached(plans):
    p, whole, _ = plans[True]
    assert p.outcome == "arrived" and np.linalg.norm(p.trajectory.p[-1] - GOAL) < 0.001
    # clearance to the margin-inflated pole >= 0: the shaft stays at least the class's margin from it (10.6 mm here)
    assert not whole.collides and whole.min_clearance >= 0.005, whole


def test_only_repelling_centre_terms_of_instrument_classes_are_flagged(tmp_path):
    cat = pole_catalogue(tmp_path / "a", True)
    ho = HorizonObstacles([SceneObstacle("pole", POLE), SceneObstacle("cat", POLE + 0.05)], cat, 3, 10)
    assert list(ho.set_kind) == [KIND_GAUSSIAN | SHAFT_FLAG, KIND_GAUSSIAN]  # the built-in cat acts at the tip
    planar = HorizonObstacles([SceneObstacle("pole", POLE[:2])], cat, 2, 10)
    assert list(planar.set_kind) == [KIND_GAUSSIAN]  # planar tasks are unchanged
    assert list(HorizonObstacles([SceneObstacle("pole", POLE)], cat, 3, 10, tool=ToolModel(shaft=False)).set_kind) \
        == [KIND_GAUSSIAN]


def test_instrument_needs_the_centre_feature():
    with pytest.raises(ValidationError, match="instrument: only for feature centre"):
        ClassSpec.model_validate({"name": "x", "plugin": "gaussian", "feature": "surface", "instrument": True})
