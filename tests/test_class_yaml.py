"""Class YAML validation: every bad case is an InputError naming the file and the field."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
import yaml
from wary.controller.base.errors import InputError
from wary.obstacle_classes.catalogue import BUILTIN_DIR
from wary.obstacle_classes.registry import Registry
from wary.obstacle_classes.schema import load_class_file, load_definition

GOOD = {
    "name": "cat",
    "plugin": "gaussian",
    "parameters": {"weight": 10.0, "covariance": [[0.0009, 0.0], [0.0, 0.0009]]},
    "geometry": {"type": "sphere", "radius": 0.02},
    "safety_margin": 0.005,
}


def write(tmp_path, doc, name="cat.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc))
    return path


def with_(**changes):
    doc = {k: v for k, v in GOOD.items()}
    for key, value in changes.items():
        if value is None:
            doc.pop(key)
        else:
            doc[key] = value
    return doc


def test_good_file_loads(tmp_path):
    spec, params = load_class_file(write(tmp_path, GOOD))
    assert spec.name == "cat" and spec.plugin == "gaussian" and spec.geometry.radius == 0.02
    assert params.weight == 10.0


@pytest.mark.parametrize(
    ("doc", "field", "says"),
    [
        (with_(colour="red"), "colour", "unknown key"),
        (with_(parameters={"weight": 1.0, "covariance": [[1e-4, 0], [0, 1e-4]], "width": 2}),
         "parameters.width", "unknown key"),
        (with_(plugin=None), "plugin", "required key is missing"),
        (with_(parameters={"covariance": [[1e-4, 0], [0, 1e-4]]}), "parameters.weight", "required key is missing"),
        (with_(parameters={"weight": 1.0, "covariance": [[1e-4, 0, 0], [0, 1e-4, 0]]}),
         "parameters.covariance", "2x2 or 3x3"),
        (with_(parameters={"weight": 1.0, "covariance": [[1e-4, 2e-4], [2e-4, 1e-4]]}),
         "parameters.covariance", "positive-definite"),
        (with_(parameters={"weight": 1.0, "covariance": [[1e-4, 0], [5e-5, 1e-4]]}),
         "parameters.covariance", "symmetric"),
        (with_(plugin="no_such_plugin"), "plugin", "unknown obstacle-class plugin"),
        (with_(plugin="my_lab.plugins:Gauss"), "plugin", "import path"),
        (with_(plugin="my_lab.gauss"), "plugin", "import path"),
        (with_(geometry={"type": "torus", "radius": 0.1}), "geometry", "torus"),
        (with_(geometry={"type": "sphere", "radius": -0.1}), "geometry.sphere.radius", "greater than 0"),
        (with_(geometry={"type": "box", "size": [0.1, 0.1]}), "geometry.box.size[2]", "missing"),
        (with_(geometry={"type": "cylinder", "radius": 0.01}), "geometry.cylinder.length", "missing"),
        (with_(geometry={"type": "mesh", "file": "nowhere.stl"}), "geometry.file", "mesh file not found"),
        (with_(safety_margin=-0.01), "safety_margin", "greater than or equal to 0"),
        (with_(feature="sideways"), "feature", "surface"),
    ],
)
def test_bad_files_name_file_and_field(tmp_path, doc, field, says):
    path = write(tmp_path, doc)
    with pytest.raises(InputError) as info:
        load_class_file(path)
    err = info.value
    assert err.file == str(path)
    assert err.field == field, str(err)
    assert says in str(err)


def test_keepout_parameters_validated(tmp_path):
    doc = {"name": "wall", "plugin": "keepout", "parameters": {"weight": 5.0, "margin": 0.0}}
    with pytest.raises(InputError) as info:
        load_class_file(write(tmp_path, doc, "wall.yaml"))
    assert info.value.field == "parameters.margin"


def test_invalid_yaml_names_line(tmp_path):
    path = tmp_path / "cat.yaml"
    path.write_text("name: cat\nplugin: [gaussian\n")
    with pytest.raises(InputError) as info:
        load_class_file(path)
    assert info.value.file == str(path) and info.value.field.startswith("line ")


def test_mesh_is_read_relative_to_the_yaml(tmp_path):
    (tmp_path / "meshes").mkdir()
    trimesh.creation.box(extents=(0.04, 0.02, 0.02)).apply_translation((1.0, 2.0, 3.0)).export(
        tmp_path / "meshes" / "brick.stl"
    )
    sub = tmp_path / "classes"
    sub.mkdir()
    doc = with_(name="brick", geometry={"type": "mesh", "file": "../meshes/brick.stl", "scale": 2.0})
    d = load_definition(write(sub, doc, "brick.yaml"))
    assert d.faces.shape == (12, 3)
    # scaled by 2 and re-centred on its bounding-box centre
    np.testing.assert_allclose(d.vertices.max(axis=0), [0.04, 0.02, 0.02], atol=1e-6)
    np.testing.assert_allclose(d.vertices.min(axis=0), [-0.04, -0.02, -0.02], atol=1e-6)


def test_unreadable_mesh_is_an_error(tmp_path):
    (tmp_path / "junk.stl").write_text("this is not a mesh")
    with pytest.raises(InputError) as info:
        load_class_file(write(tmp_path, with_(geometry={"type": "mesh", "file": "junk.stl"})))
    assert info.value.field == "geometry.file"


def test_builtin_classes_validate():
    names = {load_class_file(p, registry=Registry())[0].name for p in sorted(BUILTIN_DIR.glob("*.yaml"))}
    assert names == {"marker", "cat", "chair"}  # a task's own classes live with the task
