"""Fuzzing every YAML loader: random and mutated documents and bytes raise only ``WaryError``
(``InputError`` naming the file), never another exception.

Loaders: demonstrations (YAML + CSV), scenes, obstacle-class YAML, model directories (``skill.yaml``
and its class files, through ``read_model`` and ``load_catalogue``).
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st
from wary.controller.base.errors import InputError, WaryError
from wary.controller.formats.demonstrations import load_demonstration, read_trajectory_csv
from wary.controller.formats.scene import load_scene
from wary.controller.model.files import file_stem_problem, read_model, write_model
from wary.obstacle_classes.catalogue import load_catalogue
from wary.obstacle_classes.schema import load_definition

from tests.support.fuzzing import NASTY_STRINGS, fuzz_settings, mutated_bytes, mutated_document, values
from tests.support.paths import EXAMPLES, ROOT

DEMOS = EXAMPLES / "demos"
BUILTIN = ROOT / "obstacle_classes" / "builtin"
FUZZ = fuzz_settings(150)

SCENE = {
    "start": [0.0, 0.0], "goal": [0.1, 0.12], "duration": 2.0, "dt": 0.02, "frame": "PSM1_base",
    "obstacles": [{"class": "cat", "position": [0.06, 0.07], "size": [0.01, 0.01, 0.01]}],
    "walls": [[[0.0, 0.0], [0.1, 0.0]]], "plane_origin": [-0.05, -0.05, -0.15],
}
DEMO = {"trajectory": "demo.csv", "frame": "PSM1_base", "obstacles": [{"class": "cat", "position": [0.06, 0.07]}]}
CSV = "t,x,y\n0.0,0.0,0.0\n0.1,0.01,0.02\n0.2,0.02,0.03\n"
GEOMETRIES = (
    {"type": "sphere", "radius": 0.02}, {"type": "box", "size": [0.01, 0.02, 0.03]},
    {"type": "cylinder", "radius": 0.01, "length": 0.05}, {"type": "capsule", "radius": 0.01, "length": 0.05},
    {"type": "mesh", "file": "mesh.stl", "scale": 0.001},
)
CLASS = yaml.safe_load((BUILTIN / "cat.yaml").read_text())


def expect_only_wary_errors(load, *args):
    """Call ``load``; a WaryError is fine, any other exception fails the test (with its type)."""
    try:
        load(*args)
    except WaryError:
        pass


def dump(doc) -> bytes:
    return yaml.safe_dump(doc, allow_unicode=True).encode("utf-8")


def as_bytes(draw_doc):
    return draw_doc.map(dump)


def yaml_inputs(base: dict):
    """Mutated documents, mutated YAML text, random values and random bytes."""
    return st.one_of(
        as_bytes(mutated_document(base)),
        as_bytes(st.just(base)).flatmap(mutated_bytes),
        as_bytes(values),
        st.binary(max_size=80),
    )


@pytest.fixture(scope="module")
def workdir():
    with tempfile.TemporaryDirectory(prefix="wary-fuzz-") as d:
        yield Path(d)


# ------------------------------------------------------------------------------- scenes


@FUZZ
@given(yaml_inputs(SCENE))
def test_scene_loader(workdir, data):
    path = workdir / "scene.yaml"
    path.write_bytes(data)
    expect_only_wary_errors(load_scene, path)


# ------------------------------------------------------------------------------- demonstrations


def csv_inputs():
    rows = st.lists(st.lists(st.sampled_from(["0", "0.1", "1e999", "nan", "-", "", "x", '"', "\x00", "1" * 200]),
                             max_size=5), max_size=5)
    return st.one_of(
        st.just(CSV.encode()).flatmap(mutated_bytes),
        rows.map(lambda r: ("t,x,y\n" + "\n".join(",".join(c) for c in r)).encode()),
        st.binary(max_size=80),
        st.just(("t,x,y\n0," + "1" * 200_000 + ",0\n").encode()),  # a field beyond csv's size limit
    )


@FUZZ
@given(yaml_inputs(DEMO) | st.sampled_from(NASTY_STRINGS).map(lambda s: dump({**DEMO, "trajectory": s})),
       csv_inputs())
def test_demonstration_loader(workdir, doc, table):
    (workdir / "demo.yaml").write_bytes(doc)
    (workdir / "demo.csv").write_bytes(table)
    expect_only_wary_errors(load_demonstration, workdir / "demo.yaml")
    expect_only_wary_errors(read_trajectory_csv, workdir / "demo.csv")


def test_csv_with_a_nul_byte_names_the_file(workdir):
    (workdir / "nul.csv").write_bytes(b"t,x,y\n0,0\x00,0\n1,1,1\n")
    with pytest.raises(InputError, match=r"nul\.csv"):
        read_trajectory_csv(workdir / "nul.csv")


# ------------------------------------------------------------------------------- class YAML


@FUZZ
@given(st.sampled_from(GEOMETRIES).flatmap(lambda g: yaml_inputs({**CLASS, "geometry": g})),
       st.binary(max_size=60) | st.just(b"solid x\nendsolid x\n"))
def test_class_loader(workdir, doc, mesh):
    (workdir / "mesh.stl").write_bytes(mesh)
    (workdir / "cls.yaml").write_bytes(doc)
    expect_only_wary_errors(load_definition, workdir / "cls.yaml")


# ------------------------------------------------------------------------------- model directories


@pytest.fixture(scope="module")
def model_docs(tmp_path_factory):
    """skill.yaml and cat.yaml of a small learned model (as dicts)."""
    from wary.controller.formats.demonstrations import load_demonstration as load
    from wary.controller.learning.pipeline import LearnOptions, learn

    out = tmp_path_factory.mktemp("fuzz_model")
    demos = [load(DEMOS / f"{n}.yaml") for n in ("nominal_01", "cat_01")]
    model = learn(demos, LearnOptions(denoise="mean", horizon=10))
    write_model(out, model)
    skill = yaml.safe_load((out / "skill.yaml").read_text())
    cat = yaml.safe_load((out / "obstacle_classes" / "cat.yaml").read_text())
    return skill, cat


@FUZZ
@given(st.data())
def test_model_directory_loaders(workdir, model_docs, data):
    skill, cat = model_docs
    model = workdir / "model"
    shutil.rmtree(model, ignore_errors=True)
    (model / "obstacle_classes").mkdir(parents=True)
    which = data.draw(st.sampled_from(("skill", "class", "both")))
    skill_bytes = data.draw(yaml_inputs(skill)) if which != "class" else dump(skill)
    cat_bytes = data.draw(yaml_inputs(cat)) if which != "skill" else dump(cat)
    (model / "skill.yaml").write_bytes(skill_bytes)
    (model / "obstacle_classes" / "cat.yaml").write_bytes(cat_bytes)
    expect_only_wary_errors(read_model, model)
    expect_only_wary_errors(load_catalogue, model)


def test_the_unmutated_documents_load(workdir, model_docs):
    """The bases of the mutations are valid, so the fuzz explores near valid input."""
    (workdir / "scene.yaml").write_bytes(dump(SCENE))
    load_scene(workdir / "scene.yaml")
    (workdir / "demo.yaml").write_bytes(dump(DEMO))
    (workdir / "demo.csv").write_text(CSV)
    load_demonstration(workdir / "demo.yaml")
    (workdir / "cls.yaml").write_bytes(dump({**CLASS, "geometry": GEOMETRIES[0]}))
    load_definition(workdir / "cls.yaml")
    model = workdir / "valid_model"
    (model / "obstacle_classes").mkdir(parents=True)
    (model / "skill.yaml").write_bytes(dump(model_docs[0]))
    (model / "obstacle_classes" / "cat.yaml").write_bytes(dump(model_docs[1]))
    read_model(model)
    load_catalogue(model)


@pytest.mark.parametrize("name", [s for s in NASTY_STRINGS if file_stem_problem(s)])
def test_class_names_that_cannot_be_file_names_are_input_errors(workdir, model_docs, name):
    model = workdir / "named"
    shutil.rmtree(model, ignore_errors=True)
    (model / "obstacle_classes").mkdir(parents=True)
    (model / "skill.yaml").write_bytes(dump({**model_docs[0], "classes": [name]}))
    with pytest.raises(InputError, match=r"skill\.yaml"):
        read_model(model)
