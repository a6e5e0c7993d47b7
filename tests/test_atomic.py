"""Atomic writes of files and whole model directories (controller/base/atomic.py, model_files.write_model)."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from wary.controller.base.atomic import atomic_write_bytes, atomic_write_tree, default_file_mode
from wary.controller.base.errors import InputError
from wary.controller.model.files import check_model_target, read_model, write_model
from wary.controller.model.types import ClassParams

from tests.support.paths import EXAMPLES

EXAMPLES = EXAMPLES / "demos"


def test_file_modes_follow_the_umask_unless_given(tmp_path):
    a = atomic_write_bytes(tmp_path / "a.txt", b"x")
    b = atomic_write_bytes(tmp_path / "b.key", b"y", mode=0o600)
    assert a.stat().st_mode & 0o777 == default_file_mode()
    assert b.stat().st_mode & 0o777 == 0o600
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.key"]


def test_tree_replaces_the_whole_directory(tmp_path):
    target = tmp_path / "model"
    atomic_write_tree(target, {"skill.yaml": b"old", "obstacle_classes/dog.yaml": b"dog"})
    assert target.stat().st_mode & 0o777 != 0o700  # not mkdtemp's mode
    atomic_write_tree(target, {"skill.yaml": b"new", "obstacle_classes/cat.yaml": b"cat"})
    files = sorted(str(p.relative_to(target)) for p in target.rglob("*") if p.is_file())
    assert files == ["obstacle_classes/cat.yaml", "skill.yaml"]
    assert (target / "skill.yaml").read_bytes() == b"new"
    assert [p.name for p in tmp_path.iterdir()] == ["model"]  # no temporaries left
    with pytest.raises(ValueError):
        atomic_write_tree(target, {"../escape": b""})


def test_tree_removes_temporaries_of_dead_writers_only(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    stale = tmp_path / f".model.tmp-{int(dead.stdout)}-abc"
    stale.mkdir()
    live = tmp_path / f".model.tmp-{os.getppid()}-abc"  # a live process's (our parent's)
    live.mkdir()
    atomic_write_tree(tmp_path / "model", {"skill.yaml": b"x"})
    assert not stale.exists() and live.exists()


@pytest.fixture(scope="module")
def tiny_model():
    """A model learned from two shipped demonstrations with a short horizon (about a second)."""
    from wary.controller.formats.demonstrations import load_demonstration
    from wary.controller.learning.pipeline import LearnOptions, learn

    demos = [load_demonstration(EXAMPLES / f"{n}.yaml") for n in ("nominal_01", "cat_01")]
    return learn(demos, LearnOptions(denoise="mean", horizon=10))


def test_write_model_keeps_hand_written_files_and_drops_stale_learned_classes(tmp_path, tiny_model):
    model = tiny_model
    out = tmp_path / "m"
    write_model(out, model)
    (out / "obstacle_classes" / "stale.yaml").write_text("# learned by wary learn\nname: stale\n")
    (out / "obstacle_classes" / "crate.yaml").write_text("name: crate\nplugin: keep_out\n")
    (out / "obstacle_classes" / "crate.stl").write_bytes(b"solid crate\nendsolid crate\n")
    fewer = type(model)(**{**model.__dict__, "classes": {"cat": ClassParams(1.0, np.eye(model.dim) * 1e-4)}})
    write_model(out, fewer)
    names = sorted(p.name for p in (out / "obstacle_classes").iterdir())
    # chair.yaml: the class the demonstrations' folder defines (examples/planar/demos/obstacle_classes), copied
    assert names == ["cat.yaml", "chair.yaml", "crate.stl", "crate.yaml"]
    assert read_model(out).classes.keys() == {"cat"}


def test_write_model_refuses_a_directory_with_other_files(tmp_path, tiny_model):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match=r"notes\.txt"):
        write_model(tmp_path, tiny_model)
    assert (tmp_path / "notes.txt").read_text() == "mine"
    (tmp_path / "file").write_text("")
    with pytest.raises(InputError, match="found a file"):
        check_model_target(tmp_path / "file")


def test_an_unwritable_place_is_an_input_error(tmp_path, tiny_model):
    (tmp_path / "afile").write_text("")
    with pytest.raises(InputError, match="cannot write the model"):
        write_model(tmp_path / "afile" / "m", tiny_model)  # its parent is a file
