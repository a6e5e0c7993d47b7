"""The shipped planar examples: the learned controller beats a tuned steering-angle DMP on held-out scenes."""

from __future__ import annotations

import numpy as np
import pytest
from wary.controller.formats.demonstrations import load_demo_dir, load_demonstration
from wary.controller.formats.scene import load_scene
from wary.controller.model.files import read_model
from wary.controller.planning.plan import catalogue_for, plan
from wary.controller.skill import grid_tune, rms_distance, rollout_steering

from tests.support.paths import EXAMPLES

HELDOUT = sorted(p.stem for p in (EXAMPLES / "heldout" / "scenes").glob("*.yaml"))


@pytest.fixture(scope="module")
def steering(planar_model_dir):
    """Hoffmann's steering-angle coupling on the same DMP, (gamma, beta) grid-tuned per class on the training demos."""
    model = read_model(planar_model_dir)
    demos = [d for d in load_demo_dir(EXAMPLES / "demos") if not d.is_nominal]
    data = [(d.t - d.t[0], d.x, np.array([o.position for o in d.obstacles])) for d in demos]
    return model, grid_tune(model.skill, data, [[o.class_name for o in d.obstacles] for d in demos])


def test_heldout_scenes_cover_the_cases():
    assert {"cat", "chair", "cat_chair", "new_goal"} <= set(HELDOUT)


@pytest.mark.parametrize("name", HELDOUT)
def test_heldout_scene(planar_model_dir, steering, name):
    model, tuned = steering
    scene = load_scene(EXAMPLES / "heldout" / "scenes" / f"{name}.yaml")
    demo = load_demonstration(EXAMPLES / "heldout" / "demos" / f"{name}.yaml")
    result = plan(model, scene, catalogue_for(planar_model_dir))
    obstacles = np.array([o.position for o in scene.obstacles])
    baseline = rollout_steering(model.skill, np.array(scene.start), np.array(scene.goal), scene.duration, 0.01,
                                obstacles, [tuned[o.class_name].gamma for o in scene.obstacles],
                                [tuned[o.class_name].beta for o in scene.obstacles])
    ours = rms_distance(result.trajectory.p, demo.x)
    theirs = rms_distance(baseline.x, demo.x)
    # README "The shipped examples": ratios 0.10-0.26, clearances within 8 %, at the goal (0.03-0.04 mm,
    # at rest); the bounds sit just outside those figures (the model is learned deterministically)
    assert ours <= 0.30 * theirs, (ours, theirs)
    demonstrated = np.array([np.min(np.linalg.norm(demo.x - o, axis=1)) for o in obstacles])
    assert np.all(np.abs(result.clearances - demonstrated) <= 0.10 * demonstrated), (result.clearances, demonstrated)
    assert np.linalg.norm(result.trajectory.p[-1] - np.array(scene.goal)) <= 1e-4
    assert result.arrived, result.outcome  # at the goal and at rest
    print(f"{name}: ratio {ours / theirs:.3f}, clearances {np.round(1000 * result.clearances, 1)} / "
          f"{np.round(1000 * demonstrated, 1)} mm, goal error "
          f"{1000 * np.linalg.norm(result.trajectory.p[-1] - np.array(scene.goal)):.3f} mm")


def test_learned_classes_are_positive_definite_and_distinct(planar_model_dir):
    model = read_model(planar_model_dir)
    assert set(model.classes) == {"cat", "chair"}
    for p in model.classes.values():
        assert np.linalg.eigvalsh(p.covariance).min() > 0 and p.weight > 0
    assert model.default_class == "cat"  # demonstrated with the larger clearance
    # keep far from the cat, pass close to the chair: the cat's term reaches further
    reach = {c: np.sqrt(np.linalg.eigvalsh(p.covariance).max()) for c, p in model.classes.items()}
    assert reach["cat"] > reach["chair"]
