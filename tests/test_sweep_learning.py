"""What the sweeping task added to learning and control: attracting classes, standoffs, unchecked classes."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from wary.controller.base.errors import InputError
from wary.controller.formats.demonstrations import load_demo_dir
from wary.controller.geometry.collision import CollisionWorld
from wary.controller.geometry.shapes import Shape
from wary.controller.learning.pipeline import (
    LearnOptions,
    catalogue_features,
    catalogue_standoffs,
    demo_problem,
    learn_skill,
    response_signs,
    settings_for,
    with_standoffs,
)
from wary.controller.model.files import class_document, read_model, write_model
from wary.controller.model.types import Model
from wary.controller.obstacles.terms import HorizonObstacles, SceneObstacle
from wary.controller.problem.path_frame import path_frames
from wary.controller.tasks.sweep.classes import CLASS_DIR, sweep_catalogue
from wary.obstacle_classes.schema import parse_class

from tests.support.paths import EXAMPLES, ROOT

SWEEP_DEMOS = ROOT / "examples" / "sweep" / "demos"


def problems_of(folder):
    demos = load_demo_dir(folder)
    opts = LearnOptions()
    skill, _ = learn_skill(demos, opts)
    settings = settings_for(demos, opts)
    return [demo_problem(d, skill, settings) for d in demos if not d.is_nominal]


def test_signs_are_inferred_from_the_demonstrations():
    sweep = problems_of(SWEEP_DEMOS)
    assert response_signs(sweep, ["crumb", "vase"]) == {"crumb": -1.0, "vase": 1.0}
    planar = problems_of(EXAMPLES / "demos")
    assert response_signs(planar, ["cat", "chair"]) == {"cat": 1.0, "chair": 1.0}  # unchanged: both repel
    assert response_signs(sweep, ["crumb", "vase"], attract=()) == {"crumb": 1.0, "vase": 1.0}
    assert response_signs(sweep, ["crumb", "vase"], attract=("vase",)) == {"crumb": 1.0, "vase": -1.0}


def test_unknown_attract_class_is_an_error():
    from wary.controller.learning.pipeline import learn

    with pytest.raises(InputError, match="attract: no demonstration shows class 'sponge'"):
        learn(load_demo_dir(SWEEP_DEMOS), LearnOptions(attract=("sponge",)))


def test_standoff_moves_the_anchor_behind_the_object_along_the_path():
    assert catalogue_standoffs(["crumb", "vase", "giraffe"], (CLASS_DIR,)) == {"crumb": 0.013, "vase": 0.0,
                                                                              "giraffe": 0.0}
    assert catalogue_features(["crumb", "vase"], (CLASS_DIR,)) == {"crumb": "push", "vase": "centre"}
    p = next(p for p in problems_of(SWEEP_DEMOS) if p.classes == ("crumb",))
    moved = with_standoffs(p, {"crumb": 0.010})
    along = p.frames[0][:, 0]
    np.testing.assert_allclose(p.positions[0] - moved.positions[0], 0.010 * along, atol=1e-12)
    assert along[0] > 0.99  # the stroke goes along +x
    assert with_standoffs(p, {}).positions is p.positions


def test_path_frame_past_the_end_of_a_settling_rollout():
    # the DMP settles onto its goal (overshooting a fraction of a mm and coming back): an object pushed
    # past the goal (into the pan) must still get the stroke's direction as its first axis
    skill, _ = learn_skill(load_demo_dir(SWEEP_DEMOS), LearnOptions())
    path = skill.rollout(np.zeros(2), np.array([0.142, 0.0]), 4.0, 0.02).x
    e1 = path_frames(path, np.array([[0.15, 0.0], [0.155, 0.01], [0.17, -0.01]]))[:, :, 0]
    np.testing.assert_allclose(e1, np.broadcast_to([1.0, 0.0], (3, 2)), atol=1e-2)


def _learned_crumb(tmp_path):
    """A model folder whose learned crumb (what wary learn writes: plugin and parameters) sits over the task's."""
    d = tmp_path / "model" / "obstacle_classes"
    d.mkdir(parents=True)
    (d / "crumb.yaml").write_text("name: crumb\nplugin: gaussian\nparameters:\n  weight: -24.0\n"
                                  "  covariance: [[0.00078, 0, 0], [0, 0.00078, 0], [0, 0, 0.00078]]\n"
                                  "  frame: path\n")
    return tmp_path / "model"


def test_the_task_crumb_holds_no_reward_until_learned(tmp_path):
    task = sweep_catalogue()["crumb"]
    assert task.spec.learned and task.params is None and task.reach == 0.0
    with pytest.raises(InputError, match=r"crumb\.yaml.*learned.*no reward yet"):
        task.term(2)
    learned = sweep_catalogue(_learned_crumb(tmp_path))["crumb"]
    assert learned.term(2).weight == pytest.approx(-24.0)
    # the shapes' keys are the task's, inherited: standoff, catch, geometry, no safety check
    assert learned.spec.standoff == task.spec.standoff and learned.spec.catch == task.spec.catch
    assert learned.spec.geometry == task.spec.geometry and not learned.spec.collision_check


def test_a_learned_class_with_parameters_is_refused(tmp_path):
    from wary.obstacle_classes.schema import load_definition

    f = tmp_path / "crumb.yaml"
    f.write_text("name: crumb\nplugin: gaussian\nlearned: true\nparameters: {weight: -3.0}\n")
    with pytest.raises(InputError, match=r"crumb\.yaml.*learned: true holds no reward parameters.*weight"):
        load_definition(f)


def test_controller_anchor_uses_the_class_standoff_and_catch(tmp_path):
    cat = sweep_catalogue(_learned_crumb(tmp_path))
    obstacles = [SceneObstacle("crumb", np.array([0.05, 0.01])), SceneObstacle("vase", np.array([0.09, 0.0]))]
    ho = HorizonObstacles(obstacles, cat, 2, 5)
    nominal = np.column_stack([np.linspace(0, 0.14, 50), np.zeros(50)])
    ho.orient(nominal)
    np.testing.assert_allclose(ho.centre_anchors(), [[0.037, 0.01], [0.09, 0.0]], atol=1e-9)
    # push: the anchor is the nearest point of the line behind the crumb, within catch = 4 mm of its line
    predicted = np.column_stack([np.full(6, 0.03), [0.01, 0.012, 0.0, -0.01, 0.03, 0.015]])
    obs = ho.build(predicted)
    np.testing.assert_allclose(obs.anchors[:, 0, 0], 0.037, atol=1e-9)
    np.testing.assert_allclose(obs.anchors[:, 0, 1], [0.01, 0.012, 0.006, 0.006, 0.014, 0.014], atol=1e-9)
    np.testing.assert_allclose(obs.anchors[:, 1], np.broadcast_to([0.09, 0.0], (6, 2)))  # the vase: its centre
    assert obs.weight[0] < 0 < obs.weight[1]
    # the crumb is left out of the safety check, the vase is not
    assert not ho.check(np.full((6, 2), [0.05, 0.01])).collides
    hit = ho.check(np.full((6, 2), [0.09, 0.012]))
    assert hit.collides and hit.collision_obstacle == 1


def test_collision_world_skips_unchecked_obstacles():
    shapes = [Shape("sphere", np.zeros(3), np.array([0.01, 0, 0])), Shape("sphere", np.array([0.1, 0, 0]),
                                                                            np.array([0.01, 0, 0]))]
    world = CollisionWorld(shapes, np.zeros(2), dim=2, checked=np.array([False, True]))
    check = world.check(np.zeros((3, 2)))
    assert not check.collides and check.min_obstacle == 1 and check.min_clearance == pytest.approx(0.1 - 0.014)
    assert world.clearance(0, np.zeros(3), 0) == 0.0  # the status still reports its true clearance
    none = CollisionWorld(shapes[:1], np.zeros(1), dim=2, checked=np.array([False])).check(np.zeros((3, 2)))
    assert not none.collides and none.min_clearance == np.inf


def test_standoff_schema_and_model_round_trip(tmp_path):
    with pytest.raises(InputError, match="catch: only for feature push"):
        parse_class({"name": "x", "plugin": "gaussian", "parameters": {"weight": -1.0, "covariance": [[1e-4, 0],
                     [0, 1e-4]]}, "catch": 0.01, "feature": "centre"})
    with pytest.raises(InputError, match="standoff: only for feature centre or push"):
        parse_class({"name": "x", "plugin": "gaussian", "parameters": {"weight": -1.0, "covariance": [[1e-4, 0],
                     [0, 1e-4]]}, "standoff": 0.01, "feature": "surface"})
    spec, _ = parse_class({"name": "x", "plugin": "gaussian", "parameters": {"weight": -1.0, "covariance": [[1e-4, 0],
                           [0, 1e-4]]}, "standoff": 0.01, "feature": "centre", "collision_check": False})
    assert spec.standoff == 0.01 and not spec.collision_check
    from wary.controller.model.types import ClassParams

    doc = class_document("crumb", ClassParams(-5.0, np.eye(2) * 1e-4), 0.01, "push")
    assert doc["standoff"] == 0.01 and doc["feature"] == "push"
    assert "standoff" not in class_document("vase", ClassParams(5.0, np.eye(2) * 1e-4))
    model = read_model(write_model_copy(tmp_path))
    assert model.standoffs == {"crumb": 0.01} and model.features == {"crumb": "push"}
    learned = yaml.safe_load((tmp_path / "m" / "obstacle_classes" / "crumb.yaml").read_text())
    assert learned["standoff"] == 0.01 and learned["feature"] == "push" and "catch" not in learned
    # the learned class keeps the task's crumb's collision_check: false and its catch
    entry = sweep_catalogue(tmp_path / "m")["crumb"]
    assert not entry.spec.collision_check and entry.spec.catch == 0.004 and entry.params.weight == -5.0


def write_model_copy(tmp_path, standoffs=None, class_keys=None):
    """A tiny model with an attracting crumb (standoff) and a vase, written and read back."""
    from wary.controller.model.types import ClassParams
    from wary.controller.skill import DMP

    t = np.linspace(0, 1, 50)
    x = np.column_stack([0.1 * t, np.zeros(50)])
    demos = load_demo_dir(SWEEP_DEMOS)
    settings = settings_for(demos, LearnOptions())
    model = Model(DMP.fit(t, x), 2, 1.0, settings, np.full(2, 1e4),
                  {"crumb": ClassParams(-5.0, np.eye(2) * 1e-4), "vase": ClassParams(50.0, np.eye(2) * 4e-4)},
                  "vase", "sweep", {}, standoffs or {"crumb": 0.01}, {"crumb": "push"}, class_keys)
    write_model(tmp_path / "m", model)
    return tmp_path / "m"


def test_the_task_supplies_its_own_classes():
    from wary.obstacle_classes.registry import Registry
    from wary.obstacle_classes.schema import load_class_file

    cat = sweep_catalogue(registry=Registry())
    assert cat["crumb"].origin == cat["vase"].origin == "supplied" and cat["crumb"].source.startswith(str(CLASS_DIR))
    # the sweeping task: the crumb attracts (never the default), nothing may touch the vase
    # (its reward is learned: tests/test_sweep_learning.py::test_the_task_crumb_holds_no_reward_until_learned)
    assert cat["crumb"].spec.learned and cat["crumb"].reach == 0 and not cat["crumb"].spec.collision_check
    assert cat["vase"].params.weight > 0 and cat["vase"].spec.collision_check
    assert cat.default_name == "cat"
    names = {load_class_file(p, registry=Registry())[0].name for p in sorted(CLASS_DIR.glob("*.yaml"))}
    assert names == {"crumb", "vase"}


def test_a_plain_learn_knows_no_task_class(tmp_path):
    from wary.controller.learning.pipeline import supplied_class_keys
    from wary.obstacle_classes.catalogue import load_catalogue

    generic = load_catalogue()
    assert "crumb" not in generic and "vase" not in generic
    assert catalogue_standoffs(["crumb", "vase"]) == {"crumb": 0.0, "vase": 0.0}
    assert catalogue_features(["crumb", "vase"]) == {"crumb": "centre", "vase": "centre"}
    assert supplied_class_keys(["crumb", "vase"], ()) == {}
    # a model learned without the task's classes: its vase is a point with no margin, not the brush-sized vase
    vase = load_catalogue(write_model_copy(tmp_path))["vase"]
    assert vase.origin == "model" and vase.spec.geometry is None and vase.spec.safety_margin == 0.0
    assert read_model(tmp_path / "m").class_keys is None


def test_the_task_model_carries_its_classes(tmp_path):
    from wary.controller.learning.pipeline import supplied_class_keys
    from wary.obstacle_classes.catalogue import load_catalogue

    keys = supplied_class_keys(["crumb", "vase", "cat"], (CLASS_DIR,))
    assert set(keys) == {"crumb", "vase"}  # the cat is a built-in: a model inherits its keys when read
    assert keys["crumb"] == {"geometry": {"type": "box", "size": [0.01, 0.01, 0.008]}, "safety_margin": 0.0,
                             "collision_check": False, "catch": 0.004}
    model_dir = write_model_copy(tmp_path, {"crumb": 0.013}, keys)
    assert read_model(model_dir).class_keys == keys
    plain, task = load_catalogue(model_dir), sweep_catalogue()  # the model read without the task's folder
    for c in ("crumb", "vase"):
        for k in ("geometry", "safety_margin", "collision_check", "catch", "feature", "standoff"):
            assert getattr(plain[c].spec, k) == getattr(task[c].spec, k), (c, k)
    assert plain.default_name == "vase"  # skill.yaml's default_class, as wary learn writes it


def test_learn_cli_attract_options(tmp_path, capsys):
    from wary.controller.cli import main

    assert main(["learn", str(SWEEP_DEMOS), "-o", str(tmp_path / "m"), "-q", "--attract", "sponge"]) == 2
    assert "no demonstration shows class 'sponge'" in capsys.readouterr().err
    assert main(["learn", str(SWEEP_DEMOS), "-o", str(tmp_path / "m"), "-q", "--attract", "crumb",
                 "--repel-all"]) == 2
    assert "--attract" in capsys.readouterr().err
    assert not (tmp_path / "m").exists()
