"""``wary plan`` as a user runs it (in process): arrival time and goal error, exit 1 with the reason, goal claims."""

from __future__ import annotations

import numpy as np
import yaml
from wary.controller.cli import main
from wary.controller.formats.demonstrations import read_trajectory_csv

from tests.support.paths import EXAMPLES

GOAL = [0.2, 0.15]


def scene(tmp_path, obstacles=(), goal=GOAL):
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump({"start": [0.0, 0.0], "goal": list(goal),
                                    "obstacles": [{"class": c, "position": list(p)} for c, p in obstacles]}))
    return path


def test_arrives_and_says_when(planar_model_dir, tmp_path, capsys):
    out = tmp_path / "path.csv"
    assert main(["plan", str(EXAMPLES / "heldout" / "scenes" / "cat.yaml"), "--model", str(planar_model_dir),
                 "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "arrived at t = " in text and "goal error" in text and "note:" not in text
    t, x = read_trajectory_csv(out)
    assert np.linalg.norm(x[-1] - GOAL) <= 0.001
    assert f"arrived at t = {t[-1]:.2f} s" in text


def test_a_goal_inside_a_keep_out_is_rejected_and_nothing_written(planar_model_dir, tmp_path, capsys):
    out = tmp_path / "path.csv"
    s = scene(tmp_path, [("cat", [0.2, 0.165])])  # 15 mm from the goal: inside the cat's 15 mm + 10 mm + 4 mm
    assert main(["plan", str(s), "--model", str(planar_model_dir), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert "wary plan: goal rejected: the goal is inside the keep-out of 'cat'" in err
    assert not out.exists()


def test_a_goal_outside_the_workspace_is_rejected(planar_model_dir, tmp_path, capsys):
    s = scene(tmp_path, goal=[0.6, 0.15])
    assert main(["plan", str(s), "--model", str(planar_model_dir), "-o", str(tmp_path / "o.csv")]) == 1
    assert "goal rejected: the goal (600.0, 150.0) mm is outside the model's workspace" in capsys.readouterr().err


def test_a_goal_inside_a_reach_is_reached_and_noted_first(planar_model_dir, tmp_path, capsys):
    out = tmp_path / "path.csv"
    s = scene(tmp_path, [("cat", [0.2, 0.185])])  # 35 mm: outside the keep-out, inside the ~41 mm the cat keeps
    assert main(["plan", str(s), "--model", str(planar_model_dir), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    lines = text.splitlines()
    assert lines[0].startswith("note: the goal is 35.0 mm from 'cat', which keeps ")
    assert "the tool will end that close to it" in lines[0] and "arrived at t = " in text
    _, x = read_trajectory_csv(out)
    assert np.linalg.norm(x[-1] - GOAL) <= 0.001


def test_out_of_time_exits_1_with_the_reason_and_writes_the_path(planar_model_dir, tmp_path, capsys):
    out = tmp_path / "path.csv"
    assert main(["plan", str(scene(tmp_path)), "--model", str(planar_model_dir), "-o", str(out),
                 "--max-time", "1.5"]) == 1
    err = capsys.readouterr().err
    assert "wary plan: did not arrive within 1.50 s: " in err and "mm from the goal, moving at" in err
    t, _ = read_trajectory_csv(out)
    assert t[-1] == np.float64(1.5)


def test_bad_max_time_is_a_user_error(planar_model_dir, tmp_path, capsys):
    assert main(["plan", str(scene(tmp_path)), "--model", str(planar_model_dir), "-o", str(tmp_path / "o.csv"),
                 "--max-time", "0"]) == 2
    assert "--max-time: expected a positive number of seconds" in capsys.readouterr().err
