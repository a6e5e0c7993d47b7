"""Model directories: round trip, atomic writes, and errors naming the file and field."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from wary.controller.base.errors import InputError
from wary.controller.model.files import read_model, write_model


def test_round_trip(planar_model_dir, tmp_path):
    m = read_model(planar_model_dir)
    write_model(tmp_path, m)
    m2 = read_model(tmp_path)
    assert m2.dim == m.dim and m2.duration == m.duration and m2.default_class == m.default_class
    for c in m.classes:
        assert np.allclose(m2.classes[c].covariance, m.classes[c].covariance)
        assert m2.classes[c].weight == m.classes[c].weight
    r1 = m.skill.rollout(np.zeros(2), np.array([0.2, 0.1]), 2.0, 0.02)
    r2 = m2.skill.rollout(np.zeros(2), np.array([0.2, 0.1]), 2.0, 0.02)
    assert np.allclose(r1.x, r2.x, atol=1e-12)
    assert not list(tmp_path.rglob("*.tmp"))  # no temporary files left behind


def _broken(planar_model_dir, tmp_path, edit):
    m = read_model(planar_model_dir)
    write_model(tmp_path, m)
    doc = yaml.safe_load((tmp_path / "skill.yaml").read_text())
    edit(doc)
    (tmp_path / "skill.yaml").write_text(yaml.safe_dump(doc))
    return tmp_path


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda d: d.update(colour="red"), "colour"),
        (lambda d: d["limits"].update(vel=[0.1]), "limits.vel"),
        (lambda d: d["weights"].update(Q=[[1.0, 0.0], [0.0, -1.0]]), "weights.Q"),
        (lambda d: d.update(classes=["cat", "dog"]), "classes"),
        (lambda d: d["skill"].update(kind="spline"), "skill"),
        (lambda d: d.pop("controller"), "controller"),
    ],
)
def test_bad_model_files(planar_model_dir, tmp_path, edit, field):
    folder = _broken(planar_model_dir, tmp_path, edit)
    with pytest.raises(InputError) as err:
        read_model(folder)
    assert "skill.yaml" in str(err.value) and field in str(err.value)


def test_missing_model_directory(tmp_path):
    with pytest.raises(InputError, match="model directory not found"):
        read_model(tmp_path / "nope")
