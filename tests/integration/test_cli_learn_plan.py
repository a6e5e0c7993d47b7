"""``wary learn``, ``wary plan`` and ``wary plot`` as a user runs them (real subprocesses)."""

from __future__ import annotations

import shutil
import subprocess
import sys

import numpy as np
import pytest
from wary.controller.formats.demonstrations import read_trajectory_csv
from wary.controller.model.files import read_model

from tests.support.paths import EXAMPLES


def wary(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "wary", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


@pytest.mark.slow  # 7-12 s (a whole learn in its own process): make test-all; wary learn
# through its main() with the demonstrations' own classes is tests/test_learn_classes.py, the CLI as a process the
# tests beside it
def test_learn_writes_a_model_any_class_name(tmp_path):
    demos = tmp_path / "demos"
    demos.mkdir()
    for stem in ("nominal_01", "nominal_02", "nominal_03", "cat_01", "cat_02", "cat_03"):
        for ext in ("yaml", "csv"):
            text = (EXAMPLES / "demos" / f"{stem}.{ext}").read_text()
            # class names come from the demonstrations: rename the cat to something unheard of
            (demos / f"{stem.replace('cat', 'hedgehog')}.{ext}").write_text(
                text.replace("cat_", "hedgehog_").replace("class: cat", "class: hedgehog"))
    out = wary("learn", demos, "-o", tmp_path / "model", "--quiet")
    assert out.returncode == 0, out.stderr
    model = read_model(tmp_path / "model")
    assert set(model.classes) == {"hedgehog"}
    assert (tmp_path / "model" / "obstacle_classes" / "hedgehog.yaml").is_file()


@pytest.mark.slow  # 12 s (two CLI processes): make test-all; wary plan is tests/test_cli_plan.py, its figure
# tests/test_plot_figure.py, and the CLI as a process the tests beside it
def test_plan_and_plot(planar_model_dir, tmp_path):
    scene = EXAMPLES / "heldout" / "scenes" / "cat_chair.yaml"
    out = wary("plan", scene, "--model", planar_model_dir, "-o", tmp_path / "path.csv", "--plot", tmp_path / "p.png")
    assert out.returncode == 0, out.stderr
    assert "cat: minimum clearance" in out.stdout and "chair: minimum clearance" in out.stdout
    t, x = read_trajectory_csv(tmp_path / "path.csv")
    assert x.shape[1] == 2 and np.all(np.diff(t) > 0)
    assert np.linalg.norm(x[-1] - np.array([0.2, 0.15])) < 0.002
    assert (tmp_path / "p.png").stat().st_size > 10_000
    fig = tmp_path / "fig.png"
    out = wary("plot", "--model", planar_model_dir, "--scene", scene, "--demos",
               EXAMPLES / "heldout" / "demos" / "cat_chair.yaml", "--path", tmp_path / "path.csv", "-o", fig)
    assert out.returncode == 0, out.stderr
    assert fig.stat().st_size > 10_000


def test_user_errors_exit_2_with_file_and_field(planar_model_dir, tmp_path):
    bad = tmp_path / "scene.yaml"
    bad.write_text("start: [0, 0]\ngoal: [0.1, 0.1]\nobstacles:\n  - class: cat\n    position: [0.05]\n")
    out = wary("plan", bad, "--model", planar_model_dir, "-o", tmp_path / "o.csv")
    assert out.returncode == 2
    assert "scene.yaml" in out.stderr and "position" in out.stderr
    out = wary("learn", tmp_path / "missing", "-o", tmp_path / "m")
    assert out.returncode == 2 and "not found" in out.stderr
    shutil.rmtree(tmp_path, ignore_errors=True)


def test_unknown_label_in_a_scene_plans_as_default_class(planar_model_dir, tmp_path):
    scene = tmp_path / "s.yaml"
    scene.write_text((EXAMPLES / "heldout" / "scenes" / "cat.yaml").read_text().replace("class: cat", "class: lynx"))
    out = wary("plan", scene, "--model", planar_model_dir, "-o", tmp_path / "o.csv")
    assert out.returncode == 0, out.stderr
    assert "lynx (as cat)" in out.stdout and "unknown obstacle class 'lynx'" in out.stderr
