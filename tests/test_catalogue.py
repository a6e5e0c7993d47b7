"""The class catalogue: built-ins, model overrides, the default class and the fallback warning."""

from __future__ import annotations

import logging

import numpy as np
import pytest
import yaml
from wary.controller.base.errors import InputError
from wary.controller.obstacles.terms import HorizonObstacles, SceneObstacle
from wary.obstacle_classes.catalogue import load_catalogue
from wary.obstacle_classes.registry import Registry


def learned(model, name, weight=3.0, cov=((4e-4, 0.0), (0.0, 4e-4)), **extra):
    """A class file as ``wary learn`` writes it: plugin gaussian, parameters {weight, covariance}."""
    folder = model / "obstacle_classes"
    folder.mkdir(parents=True, exist_ok=True)
    doc = {"name": name, "plugin": "gaussian", "parameters": {"weight": weight, "covariance": [list(r) for r in cov]}}
    doc.update(extra)
    (folder / f"{name}.yaml").write_text(yaml.safe_dump(doc))


def test_builtins_and_their_origins():
    cat = load_catalogue(registry=Registry())
    assert cat.names() == ["cat", "chair", "marker"]  # a task's classes live with the task
    for name in cat.names():
        assert cat[name].origin == "built-in" and cat[name].source.endswith(f"builtin/{name}.yaml")
    # keep far from the cat, pass close to the chair
    assert cat["cat"].reach > cat["marker"].reach > cat["chair"].reach
    assert cat.default_name == "cat"


def test_supplied_class_folders_layer_over_the_builtins(tmp_path):
    supplied = tmp_path / "task"
    learned(supplied, "cat", weight=9.0)  # overrides the built-in cat, keeps its shape
    learned(supplied, "sponge", geometry={"type": "sphere", "radius": 0.02}, safety_margin=0.004)
    model = tmp_path / "model"
    learned(model, "sponge", weight=-2.0)  # a model's class overrides the supplied one, keeps its shape
    cat = load_catalogue(model, registry=Registry(), class_dirs=[supplied / "obstacle_classes"])
    assert cat["cat"].origin == "supplied" and cat["cat"].params.weight == 9.0
    assert cat["cat"].overrides.startswith("built-in") and cat["cat"].spec.geometry.type == "sphere"
    sponge = cat["sponge"]
    assert sponge.origin == "model" and sponge.params.weight == -2.0 and sponge.overrides.startswith("supplied")
    assert sponge.spec.geometry.radius == 0.02 and sponge.spec.safety_margin == 0.004
    assert "sponge" not in load_catalogue(registry=Registry())


def test_model_class_overrides_builtin_and_inherits_its_shape(tmp_path):
    learned(tmp_path, "cat", weight=7.5)
    learned(tmp_path, "sponge")
    cat = load_catalogue(tmp_path, registry=Registry())
    entry = cat["cat"]
    assert entry.origin == "model" and entry.params.weight == 7.5
    assert entry.overrides.startswith("built-in")
    # the learned file has no geometry: the built-in cat's sphere and margin are kept
    assert entry.spec.geometry.type == "sphere" and entry.spec.safety_margin == 0.01
    assert cat["sponge"].origin == "model" and cat["sponge"].spec.geometry is None


def test_model_geometry_replaces_the_builtin(tmp_path):
    learned(tmp_path, "chair", geometry={"type": "sphere", "radius": 0.05}, safety_margin=0.0)
    entry = load_catalogue(tmp_path, registry=Registry())["chair"]
    assert entry.spec.geometry.type == "sphere" and entry.spec.safety_margin == 0.0


def test_default_class_from_skill_yaml(tmp_path):
    learned(tmp_path, "sponge")
    (tmp_path / "skill.yaml").write_text("default_class: marker\nother_key: 1\n")
    cat = load_catalogue(tmp_path, registry=Registry())
    assert cat.default_name == "marker" and "skill.yaml" in cat.default_reason


def test_default_class_must_exist(tmp_path):
    (tmp_path / "skill.yaml").write_text("default_class: unicorn\n")
    with pytest.raises(InputError) as info:
        load_catalogue(tmp_path, registry=Registry())
    assert info.value.field == "default_class" and info.value.file.endswith("skill.yaml")


def test_default_rule_picks_the_most_conservative(tmp_path):
    learned(tmp_path, "wall", weight=1.0, cov=((0.0036, 0.0), (0.0, 0.0004)))  # 6 cm along x: widest reach
    learned(tmp_path, "magnet", weight=-5.0, cov=((0.01, 0.0), (0.0, 0.01)))  # attracts: never the default
    cat = load_catalogue(tmp_path, registry=Registry())
    assert cat.default_name == "wall"


def test_class_name_must_match_file_name(tmp_path):
    learned(tmp_path, "cat")
    (tmp_path / "obstacle_classes" / "cat.yaml").rename(tmp_path / "obstacle_classes" / "dog.yaml")
    with pytest.raises(InputError) as info:
        load_catalogue(tmp_path, registry=Registry())
    assert info.value.field == "name" and info.value.file.endswith("dog.yaml")


def test_missing_model_dir_is_an_error(tmp_path):
    with pytest.raises(InputError, match="model directory not found"):
        load_catalogue(tmp_path / "nope", registry=Registry())


def test_unknown_label_falls_back_to_default_class_and_warns(caplog):
    cat = load_catalogue(registry=Registry())
    with caplog.at_level(logging.WARNING, logger="wary.obstacle_classes.catalogue"):
        entry = cat.resolve("giraffe")
        again = cat.resolve("giraffe")
        known = cat.resolve("chair")
    assert entry is again is cat["cat"]
    assert known is cat["chair"]
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1  # once per label, not once per control step
    assert "giraffe" in warnings[0].getMessage() and "'cat'" in warnings[0].getMessage()


def test_obstacle_builder_uses_the_default_for_unknown_labels(caplog):
    cat = load_catalogue(registry=Registry())
    with caplog.at_level(logging.WARNING):
        ho = HorizonObstacles([SceneObstacle("giraffe", np.array([0.05, 0.0]))], cat, 2, 10)
    assert ho.entries[0].name == "cat" and ho.weight[0] == cat["cat"].params.weight
    assert any("giraffe" in r.getMessage() for r in caplog.records)


def test_detected_size_shapes_a_class_without_geometry(tmp_path):
    learned(tmp_path, "sponge")
    cat = load_catalogue(tmp_path, registry=Registry())
    ho = HorizonObstacles(
        [SceneObstacle("sponge", np.array([0.0, 0.0]), np.array([0.04, 0.02, 0.01])),
         SceneObstacle("cat", np.array([0.1, 0.0]), np.array([0.5, 0.5, 0.5]))],
        cat, 2, 10,
    )
    assert ho.shapes[0].kind == "box"
    np.testing.assert_allclose(ho.shapes[0].dims, [0.02, 0.01, 0.005])
    assert ho.shapes[1].kind == "sphere" and ho.shapes[1].dims[0] == 0.015  # the class's own shape wins
