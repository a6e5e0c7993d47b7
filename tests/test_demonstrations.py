"""Demonstration and scene files: round trip and every bad-input error names file and field."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from wary.controller.base.errors import InputError
from wary.controller.formats.demonstrations import load_demo_dir, load_demonstration, write_demonstration
from wary.controller.formats.scene import ObstacleSpec, load_scene


def _write(tmp_path, yaml_text: str, csv_text: str | None, name: str = "d"):
    (tmp_path / f"{name}.yaml").write_text(yaml_text)
    if csv_text is not None:
        (tmp_path / f"{name}.csv").write_text(csv_text)
    return tmp_path / f"{name}.yaml"


GOOD_CSV = "t,x,y\n0,0,0\n0.1,0.01,0.0\n0.2,0.02,0.01\n"


@given(st.integers(2, 3), st.integers(2, 40), st.integers(0, 3))
def test_round_trip(tmp_path_factory, dim, n, n_obs):
    rng = np.random.default_rng(n * 10 + dim)
    t = np.cumsum(rng.uniform(0.005, 0.05, n))
    x = rng.normal(0, 0.05, (n, dim))
    obs = [ObstacleSpec.model_validate({"class": f"c{i}", "position": rng.normal(0, 0.1, dim).tolist()})
           for i in range(n_obs)]
    folder = tmp_path_factory.mktemp("rt")
    write_demonstration(folder, "demo", t, x, obs, frame="PSM1_base")
    d = load_demonstration(folder / "demo.yaml")
    assert np.allclose(d.t, t, atol=1e-6) and np.allclose(d.x, x, atol=1e-7)
    assert [o.class_name for o in d.obstacles] == [o.class_name for o in obs]
    assert d.frame == "PSM1_base" and d.is_nominal == (n_obs == 0)


@pytest.mark.parametrize(
    ("yaml_text", "csv_text", "field", "words"),
    [
        ("trajectory: d.csv\n", None, "trajectory", "not found"),
        ("trajectory: d.csv\n", "t,x,q\n0,0,0\n1,1,1\n", "line 1", "header"),
        ("trajectory: d.csv\n", "t,x,y\n0,0,0\n0.1,nan,0\n", "line 3", "NaN"),
        ("trajectory: d.csv\n", "t,x,y\n0,0,0\n0.1,0,0\n0.1,0,0\n", "line 4", "time must increase"),
        ("trajectory: d.csv\n", "t,x,y\n0,0,0\n0.1,0,abc\n", "line 3", "numbers"),
        ("trajectory: d.csv\n", "t,x,y\n0,0,0\n0.1,0\n", "line 3", "columns"),
        ("trajectory: d.csv\nobstacles:\n  - class: cat\n    position: [0, 0, 0]\n", GOOD_CSV,
         "obstacles[0].position", "coordinates"),
        ("trajectory: d.csv\ncolour: red\n", GOOD_CSV, "colour", "unknown key"),
        ("trajectory: d.csv\nobstacles:\n  - class: cat\n    position: [0, 0]\n    speed: 3\n", GOOD_CSV,
         "obstacles[0].speed", "unknown key"),
        ("frame: x\n", GOOD_CSV, "trajectory", "missing"),
        ("trajectory: [oops\n", GOOD_CSV, "line", "invalid YAML"),
    ],
)
def test_bad_input_names_file_and_field(tmp_path, yaml_text, csv_text, field, words):
    path = _write(tmp_path, yaml_text, csv_text)
    with pytest.raises(InputError) as err:
        load_demonstration(path)
    msg = str(err.value)
    assert str(path.name) in msg or "d.csv" in msg
    assert field in msg and words in msg


def test_dimension_mismatch_across_directory(tmp_path):
    _write(tmp_path, "trajectory: a.csv\n", GOOD_CSV, "a")
    _write(tmp_path, "trajectory: b.csv\n", "t,x,y,z\n0,0,0,0\n1,1,1,1\n", "b")
    with pytest.raises(InputError, match=r"b\.yaml: trajectory: trajectory is 3-D"):
        load_demo_dir(tmp_path)


def test_scene_errors(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("start: [0, 0]\ngoal: [1, 1, 1]\n")
    with pytest.raises(InputError, match="goal: expected 2 coordinates"):
        load_scene(p)
    p.write_text("start: [0, 0]\ngoal: [1, 1]\ndt: -1\n")
    with pytest.raises(InputError, match=r"s\.yaml: dt"):
        load_scene(p)
