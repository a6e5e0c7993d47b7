"""``--skill dsgmr`` end to end without processes: ``wary learn`` records the kind, ``wary plan`` and the control
step that ``wary run`` ticks follow it to the goal (``wary sweep --skill dsgmr``: README, the sweeping task)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
import yaml
from wary.controller.cli import main
from wary.controller.formats.demonstrations import read_trajectory_csv
from wary.controller.formats.scene import load_scene
from wary.controller.model.files import read_model
from wary.controller.service.states import HOLDING, STOPPED
from wary.controller.skill.dsgmr import DSGMR

from tests.support.control_loop import Loop, scene_detections
from tests.support.paths import EXAMPLES

# a small training set: three sweeps over an empty table and three with a cat (the learning time of make test)
DEMOS = ("nominal_01", "nominal_02", "nominal_03", "cat_01", "cat_03", "cat_05")


@pytest.fixture(scope="module")
def dsgmr_model(tmp_path_factory):
    root = tmp_path_factory.mktemp("dsgmr")
    demos = root / "demos"
    demos.mkdir()
    for name in DEMOS:
        for suffix in (".yaml", ".csv"):
            shutil.copy(EXAMPLES / "demos" / f"{name}{suffix}", demos / f"{name}{suffix}")
    assert main(["learn", str(demos), "--skill", "dsgmr", "-o", str(root / "model"), "-q"]) == 0
    return root / "model"


def test_the_model_records_its_skill_kind(dsgmr_model):
    doc = yaml.safe_load((dsgmr_model / "skill.yaml").read_text())
    assert doc["skill"]["kind"] == "dsgmr" and doc["training"]["skill"] == "dsgmr"
    model = read_model(dsgmr_model)
    assert isinstance(model.skill, DSGMR) and model.classes["cat"].weight > 0


def test_plan_follows_the_dsgmr_skill_to_the_goal(dsgmr_model, tmp_path, capsys):
    out = tmp_path / "path.csv"
    scene = EXAMPLES / "heldout" / "scenes" / "cat.yaml"
    assert main(["plan", str(scene), "--model", str(dsgmr_model), "-o", str(out)]) == 0
    assert "arrived at t = " in capsys.readouterr().out
    _, x = read_trajectory_csv(out)
    s = load_scene(scene)
    assert np.linalg.norm(x[-1] - s.goal) <= 0.001
    cat = np.array(s.obstacles[0].position)
    assert np.min(np.linalg.norm(x - cat, axis=1)) > 0.02  # the learned cat keeps the tool away


def test_the_control_step_of_wary_run_reaches_the_goal_with_it(dsgmr_model):
    s = load_scene(EXAMPLES / "heldout" / "scenes" / "cat.yaml")
    loop = Loop(dsgmr_model, s.start)
    loop.set_detections(scene_detections(s, loop.frame))
    loop.send_goal(s.goal)
    loop.run(12.0, loop.until_state(HOLDING, STOPPED))
    assert loop.ctl.state == HOLDING, loop.ctl.reason
    assert np.linalg.norm(loop.path[-1] - np.array(s.goal)) < loop.ctl.settings.goal_tolerance
    assert loop.min_distance(s.obstacles[0].position) > 0.02
