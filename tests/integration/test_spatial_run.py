"""3-D through the real processes: ``wary sim`` with a 3-D scene, ``wary run`` with a 3-D model (the tool's
shaft in the collision check), a goal in PSM1_base reached with no contact in PyBullet.

* a held-out scene of the shipped 3-D example (examples/spatial: the built-in cat, the example's vase);
* a user's class whose name is a built-in's: demonstrations that pass a small "cat" at 22 mm, inside the
  built-in cat's 29 mm keep-out, make ``wary learn`` fail with one line for the class; the same
  demonstrations with ``obstacle_classes/cat.yaml`` beside them learn, and the model runs to the goal.
"""

from __future__ import annotations

import subprocess
import sys
from typing import NamedTuple

import numpy as np
import pytest
import yaml
from wary.controller.client.controller import ControllerClient, wait_until
from wary.controller.client.processes import WaryProcess, free_tcp_port, loopback
from wary.controller.client.starvation import starvation_evidence
from wary.controller.formats.demonstrations import write_demonstration
from wary.controller.formats.scene import ObstacleSpec, load_scene
from wary.controller.model.files import read_model
from wary.controller.planning.plan import catalogue_for, plan
from wary.sim.demonstrator import Demonstrator, Response, spatial_board
from wary.sim.launch import SimProcess

from tests.support.paths import SPATIAL
from tests.support.service_rig import RERUN_ON_STALL, load_stall, raise_if_starved

pytestmark = pytest.mark.integration


class Ran(NamedTuple):
    """One motion through the processes: the final status, the measured path (n, 3) m, the simulator's
    contacts per obstacle, and the simulator's evidence of starvation during it (None: it kept its schedule)."""

    end: dict
    path: np.ndarray
    contacts: dict
    starved: str | None


def run_scene(model_dir, scene_file, *sim_args: str, holding: bool = True) -> Ran:
    """``wary sim`` (the scene, the tool at its start; ``sim_args`` more options) and ``wary run`` (the model):
    send the scene's goal, wait for the end (``holding``: require it to end there)."""
    scene = load_scene(scene_file)
    sim_port, ctl_port = free_tcp_port(), free_tcp_port()
    sim = SimProcess("--enabled", "--at-start", "--scene", str(scene_file), *sim_args, port=sim_port)
    ctl = WaryProcess("run", "--model", str(model_dir), "--listen", loopback(ctl_port), "--connect", loopback(sim_port),
                      name="run")
    client = None
    try:
        sim.start()
        ctl.start()
        client = ControllerClient([loopback(sim_port), loopback(ctl_port)])
        assert wait_until(lambda: client.status is not None and client.status["arm_problem"] == "", 120), \
            (client.status, ctl.log_text()[-2000:], sim.log_text()[-2000:])
        sim_before = client.fresh_sim_status() or {}
        before = sim_before.get("contacts", {})
        client.start_recording()
        client.send_goal(np.array(scene.goal, float))
        end = client.wait_state(("holding", "stopped", "fault"), 60)
        path = client.stop_recording()
        assert end is not None, ctl.log_text()[-3000:]
        raise_if_starved(end, client, sim_before)  # a LoadStall only with the simulator's evidence
        assert end["state"] == "holding" or not holding, (end["state"], end["reason"], ctl.log_text()[-3000:])
        sim_after = client.fresh_sim_status() or {}
        contacts = {k: v - before.get(k, 0) for k, v in sim_after.get("contacts", {}).items()}
        return Ran(end, path, contacts, starvation_evidence(sim_before, sim_after))
    finally:
        if client is not None:
            client.close()
        ctl.cleanup()
        sim.cleanup()


@pytest.mark.slow  # needs the 3-D example learned (44-60 s): make test-all; 3-D poses and oriented objects through
# the processes are tests/integration/test_sim_oriented.py and test_record_integration.py
@RERUN_ON_STALL
def test_a_heldout_3d_scene_runs_to_the_goal_without_contact(spatial_model_dir):
    scene_file = SPATIAL / "heldout" / "scenes" / "cat_vase.yaml"
    scene = load_scene(scene_file)
    end, path, contacts, starved = run_scene(spatial_model_dir, scene_file)
    assert sum(contacts.values()) == 0, contacts
    # README "In 3-D": at the goal (0.05 mm), 41.4 / 24.4 mm from the cat / the vase against 41.9 / 24.3
    # planned; the bounds: the controller's own arrival test (1 mm), executed within 5 % of planned
    assert np.linalg.norm(path[-1] - np.array(scene.goal)) < 0.001
    assert end["counts"]["pauses"] == 0  # never a protective stop: the shaft and the tip kept clear
    planned = plan(read_model(spatial_model_dir), scene, catalogue_for(spatial_model_dir)).clearances
    for ob, want in zip(scene.obstacles, planned, strict=True):  # each object's learned distance, kept
        executed = float(np.min(np.linalg.norm(path - np.array(ob.position), axis=1)))
        if abs(executed - want) > 0.05 * want and starved:  # the simulated arm fell behind its commands
            load_stall(f"{ob.class_name} passed at {1000 * executed:.1f} mm, planned {1000 * want:.1f} mm; "
                       f"the simulator was starved: {starved}")
        assert abs(executed - want) <= 0.05 * want, (ob.class_name, executed, want)


def _teach_a_small_cat(folder):
    """2 obstacle-free demonstrations and 2 that pass a cat at 22 mm from its centre, in 3-D."""
    person = Demonstrator(spatial_board(), {"cat": Response(0.022, 0.03)}, duration=3.5, seed=5)
    for i in range(2):
        t, x = person.demonstrate([])
        write_demonstration(folder, f"nominal_{i + 1:02d}", t, x, frame="PSM1_base")
    places = [(0.40, (0.004, -0.006)), (0.55, (-0.005, -0.004))]
    for i, (f, off) in enumerate(places):
        p = person.place(f, off)
        t, x = person.demonstrate([("cat", p)])
        spec = ObstacleSpec.model_validate({"class": "cat", "position": [float(v) for v in p]})
        write_demonstration(folder, f"cat_{i + 1:02d}", t, x, [spec], frame="PSM1_base")
    return person


@pytest.mark.slow  # 20 s (two wary learn runs): make test-all; the refusal and the user's file in learning are
# tests/test_learn_classes.py, a 3-D model through the processes the held-out scene above
def test_a_users_class_named_like_a_built_in_fails_then_learns_and_runs_with_its_own_file(tmp_path):
    demos = tmp_path / "demos"
    person = _teach_a_small_cat(demos)
    learn = [sys.executable, "-m", "wary", "learn", str(demos), "-o", str(tmp_path / "model"), "-q"]
    res = subprocess.run(learn, capture_output=True, text=True, timeout=600)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 2 and lines[1].startswith("  cat: the demonstrations bring "), res.stderr
    assert "inside its keep-out of 29." in lines[1] and "builtin/cat.yaml" in lines[1]
    assert str(demos / "obstacle_classes" / "cat.yaml") in lines[1]
    assert not (tmp_path / "model").exists()
    # what the user's cat is: a 12 mm ball (a toy), 3 mm of margin
    (demos / "obstacle_classes").mkdir()
    (demos / "obstacle_classes" / "cat.yaml").write_text(yaml.safe_dump({
        "name": "cat", "plugin": "gaussian", "parameters": {"weight": 5.0, "covariance": (np.eye(3) * 2e-4).tolist()},
        "geometry": {"type": "sphere", "radius": 0.006}, "safety_margin": 0.003}))
    res = subprocess.run(learn[:-1], capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    assert f"from {demos / 'obstacle_classes' / 'cat.yaml'} (copied into the model's class file)" in res.stderr
    board = spatial_board()
    cat = person.place(0.5, (-0.003, -0.006))
    scene_file = tmp_path / "scene.yaml"
    scene_file.write_text(yaml.safe_dump({"start": board.start.tolist(), "goal": board.goal.tolist(),
                                          "obstacles": [{"class": "cat", "position": cat.tolist()}]}))
    end, path, contacts, _ = run_scene(tmp_path / "model", scene_file)
    assert sum(contacts.values()) == 0 and end["counts"]["pauses"] == 0, (contacts, end["counts"])
    assert np.linalg.norm(path[-1] - board.goal) < 0.002
    executed = float(np.min(np.linalg.norm(path - cat, axis=1)))
    assert 0.013 < executed < 0.029, executed  # outside its own keep-out, inside the built-in's


@pytest.mark.slow  # 17 s: make test-all; the shaft's term on this pole is tests/test_instrument_terms.py, the shaft
# in the processes' collision check the held-out scene above
def test_a_tall_object_in_the_shafts_way_is_passed_round_through_the_processes(tmp_path):
    """The pole of tests/test_instrument_terms.py (a 6 cm cylinder 3 cm above the tip's path, on the shaft's
    line) with ``instrument: true``: wary sim builds it as a cylinder (``--classes``), wary run's plan takes
    the shaft round it: at the goal, no protective stop, 0 PyBullet contacts of any instrument link with it."""
    from wary.controller.model.files import write_model

    from tests.test_instrument_terms import GOAL, POLE, START, pole_catalogue, straight_model

    scene_file = tmp_path / "scene.yaml"
    scene_file.write_text(yaml.safe_dump({"start": START.tolist(), "goal": GOAL.tolist(), "frame": "PSM1_base",
                                          "obstacles": [{"class": "pole", "position": POLE.tolist()}]}))
    ends = {}
    for instrument in (True, False):
        model_dir = tmp_path / f"model_{instrument}"
        write_model(model_dir, straight_model())
        pole_catalogue(tmp_path / f"classes_{instrument}", instrument)
        (model_dir / "obstacle_classes").mkdir(exist_ok=True)
        (model_dir / "obstacle_classes" / "pole.yaml").write_text(
            (tmp_path / f"classes_{instrument}" / "obstacle_classes" / "pole.yaml").read_text())
        ends[instrument] = run_scene(model_dir, scene_file, "--classes", str(model_dir), holding=instrument)
    end, path, contacts, _ = ends[True]
    assert contacts and sum(contacts.values()) == 0, contacts
    assert end["counts"]["pauses"] == 0, end["counts"]  # no protective stop: the plan kept the shaft clear
    assert np.linalg.norm(path[-1] - GOAL) < 0.001
    # the same class at the tip: the plan leads the shaft into the pole, the FCL check stops the arm before it
    tip_end, _, tip_contacts, _ = ends[False]
    assert tip_end["state"] == "stopped" and tip_end["reason"].startswith("protective stop: the planned path "
                                                                          "collides with 'pole'"), tip_end["reason"]
    assert sum(tip_contacts.values()) == 0, tip_contacts
