"""The model-directory watcher (:mod:`wary.controller.service.model_watch`): staged, invalid, missing."""

from __future__ import annotations

import dataclasses
import shutil

import pytest
from wary.controller.base.errors import InputError
from wary.controller.model.files import read_model, write_model
from wary.controller.service.model_watch import (
    INVALID,
    LOADED,
    MISSING,
    STAGED,
    ModelWatcher,
    load_consistently,
    model_identity,
)


@pytest.fixture
def model_dir(planar_model_dir, tmp_path):
    d = tmp_path / "model"
    shutil.copytree(planar_model_dir, d)
    return d


def test_identity_changes_with_a_new_learn_and_is_none_when_gone(model_dir):
    a = model_identity(model_dir)
    assert a is not None and a == model_identity(model_dir)
    write_model(model_dir, read_model(model_dir))  # the same model, written again: new files
    assert model_identity(model_dir) not in (None, a)
    (model_dir / "skill.yaml").unlink()
    assert model_identity(model_dir) is None
    assert model_identity(model_dir / "nope") is None


def test_a_new_model_is_staged_once_and_then_loaded(model_dir):
    w = ModelWatcher(model_dir, load_consistently(model_dir))
    w.check()
    assert w.on_disk == LOADED and w.take_staged() is None
    old = read_model(model_dir)
    write_model(model_dir, dataclasses.replace(old, duration=2 * old.duration))
    w.check()
    assert w.on_disk == STAGED and w.status()["staged_models"] == 1
    new = w.take_staged()
    assert new is not None and new.model.duration == pytest.approx(2 * old.duration)
    assert w.take_staged() is None and w.on_disk == LOADED and w.status()["latest"] == new.digest
    w.check()  # nothing changed since
    assert w.take_staged() is None


def test_an_invalid_model_keeps_the_loaded_one_and_says_why(model_dir):
    loaded = load_consistently(model_dir)
    w = ModelWatcher(model_dir, loaded)
    text = (model_dir / "skill.yaml").read_text()
    (model_dir / "skill.yaml").write_text(text.replace("format: wary-model/1", "format: wary-model/9"))
    w.check()
    assert w.on_disk == INVALID and "skill.yaml" in w.error and w.take_staged() is None
    assert w.status()["latest"] == loaded.digest
    (model_dir / "skill.yaml").write_text(text)  # fixed: the same model as before
    w.check()
    assert w.on_disk == LOADED and w.error == "" and w.take_staged() is None


def test_a_deleted_directory_is_missing_and_a_model_written_there_again_is_staged(model_dir):
    model = read_model(model_dir)
    w = ModelWatcher(model_dir, load_consistently(model_dir))
    shutil.rmtree(model_dir)
    w.check()
    assert w.on_disk == MISSING and w.take_staged() is None
    w.check()
    assert w.on_disk == MISSING
    write_model(model_dir, dataclasses.replace(model, duration=3 * model.duration))
    w.check()
    assert w.on_disk == STAGED and w.take_staged().model.duration == pytest.approx(3 * model.duration)


def test_loading_a_missing_model_names_it(tmp_path):
    with pytest.raises(InputError, match="model directory not found"):
        load_consistently(tmp_path / "nope")


def test_the_watcher_thread_notices_a_change(model_dir):
    import time

    w = ModelWatcher(model_dir, load_consistently(model_dir), period=0.05).start()
    try:
        old = read_model(model_dir)
        write_model(model_dir, dataclasses.replace(old, duration=2 * old.duration))
        end = time.monotonic() + 10
        while time.monotonic() < end and w.on_disk != STAGED:
            time.sleep(0.02)
        assert w.on_disk == STAGED
    finally:
        w.close()
