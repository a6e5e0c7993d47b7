"""``wary run`` as a process against ``wary sim`` as a process, driven by a client over Zenoh on loopback.

Every process listens on a free loopback port and is killed at the end (its own process group).
``wary demo`` runs the ground-truth cat/chair scene end to end; the other tests share one
simulator (empty scene, default plane) and one controller that takes its obstacles from a key
the test publishes on (``test/obstacles``), so that obstacles can appear, move and carry
unknown labels.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from wary.controller.client.controller import wait_until
from wary.controller.client.processes import free_tcp_port, loopback
from wary.controller.formats.plane import to_base, to_plane
from wary.controller.formats.scene import Scene, load_scene
from wary.controller.model.files import read_model
from wary.controller.obstacles.terms import HorizonObstacles, SceneObstacle
from wary.controller.planning.plan import plan
from wary.controller.service.goals import nominal_duration
from wary.controller.tasks.demo import STARVED_NOTE
from wary.controller.wire import codec
from wary.controller.wire.errors import DecodeError
from wary.obstacle_classes.catalogue import load_catalogue
from wary.sim.launch import SimProcess
from wary.sim.layout import default_obstacle_geometry

from tests.support.paths import SCENES
from tests.support.service_rig import (
    NEVER_RERUN,
    OBSTACLES_KEY,
    ORIGIN,
    RERUN_ON_STALL,
    Rig,
    load_stall,
    nominal_path,
    raise_if_starved,
)

pytestmark = pytest.mark.integration

KEEP_OUT_CAT = 0.015 + 0.010 + 0.004  # m: cat sphere + its safety margin + the tool tip


# ------------------------------------------------------------------------------------------ wary demo


@RERUN_ON_STALL
def test_wary_demo_reaches_the_goal_keeping_each_class_distance_without_collision(planar_model_dir, tmp_path):
    out = tmp_path / "demo.png"
    proc = subprocess.run([sys.executable, "-m", "wary", "demo", "--model", str(planar_model_dir), "-o", str(out)],
                          capture_output=True, text=True, timeout=240)
    if proc.returncode != 0 and STARVED_NOTE in proc.stderr:  # a stop, and the simulator's evidence with it
        lines = proc.stderr.splitlines()
        load_stall(" / ".join([lines[0], *(x for x in lines if STARVED_NOTE in x)]))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "(given)" in proc.stdout and "time to goal" in proc.stdout and "latency p50" in proc.stdout
    assert f"--model {planar_model_dir}, then open Foxglove on ws://localhost:8765" in proc.stdout  # the live view
    assert out.is_file() and out.stat().st_size > 10_000
    fig = json.loads(out.with_suffix(".json").read_text())
    assert fig["goal_error_m"] < 0.002
    # the machine's CPU pressure over the motion (Linux PSI, from sim/status), where the kernel has it
    assert fig["cpu_pressure"] is None or 0.0 <= fig["cpu_pressure"] <= 1.05  # a share of the wall time
    scene = load_scene(SCENES / "cat_chair.yaml")
    assert set(fig["classes"]) == {"cat", "chair"}
    for label, c in fig["classes"].items():
        assert c["class"] == label
        assert c["executed_m"] == pytest.approx(c["planned_m"], rel=0.20), label
    assert fig["contacts"] and not any(fig["contacts"].values())  # PyBullet: the arm touched nothing
    # FCL: the executed path against the obstacles as the simulator publishes them (size = its body)
    path = np.array(fig["executed_path_m"])
    obstacles = [SceneObstacle(o.class_name, np.array(o.position), default_obstacle_geometry(o).size)
                 for o in scene.obstacles]
    world = HorizonObstacles(obstacles, load_catalogue(planar_model_dir), 2, len(path) - 1)
    check = world.check(path)
    assert not check.collides and check.min_clearance > 0.0
    # the figure exists and is sane: the loop ticks on most measured_cp samples (500 Hz). Not a budget: the
    # 500 Hz one is bench/loop.py's; with the integration suite's other processes on the 2 cores this
    # machine's fresh-clone runs measured 369-393 Hz, which the earlier "> 400" failed twice
    assert 200 < fig["loop"]["rate_hz"] < 600


# ------------------------------------------------------------------------------------------ shared rig


@pytest.fixture(scope="module")
def rig(planar_model_dir):
    r = Rig(planar_model_dir)
    try:
        yield r.start()
    finally:
        r.stop()




@RERUN_ON_STALL
def test_an_obstacle_published_mid_motion_is_avoided(rig):
    c = rig.client
    c.publish_obstacles([])
    start, goal = np.array([0.0, 0.0]), np.array([0.15, 0.12])  # long enough that the goal is out of its reach
    rig.ready_at(start)
    nominal = nominal_path(rig.model_dir, to_plane(c.position()[None], ORIGIN)[0], goal)
    cat = nominal.x[len(nominal.x) // 2]  # on the nominal path, half way
    c.start_recording()
    rig.mark()
    c.send_goal(to_base(goal, ORIGIN)[0])
    time.sleep(0.25 * nominal.t[-1])  # a quarter of the way: then the cat appears
    raise_if_starved(c.status, c, rig.sim_before)  # stopped stale already: the rerun rule
    assert c.status["state"] == "moving", c.status
    here = to_plane(c.position()[None], ORIGIN)[0]
    assert np.linalg.norm(here - cat) > 0.03  # it appears ahead of the tool, not on it
    det = codec.Detection("cat", to_base(cat, ORIGIN)[0], np.full(3, 0.01), id="cat_late")
    for _ in range(3):
        c.publish_obstacles([det])
        time.sleep(0.05)
    end, path = rig.finish()
    assert end["state"] == "holding", (end, rig.logs())
    assert np.linalg.norm(path[-1] - goal) < 0.002
    clearance = float(np.min(np.linalg.norm(path - cat, axis=1)))
    assert clearance > KEEP_OUT_CAT, clearance
    (ob,) = end["obstacles"]
    assert ob["id"] == "cat_late" and ob["class"] == "cat"


@pytest.mark.slow  # 4 s: make test-all; the same in the control step is tests/test_service_control.py
@RERUN_ON_STALL
def test_an_unknown_class_label_is_handled_as_the_default_class(rig, planar_model_dir):
    c = rig.client
    start, goal = np.array([0.15, 0.12]), np.array([0.0, 0.0])
    rig.ready_at(start)
    here = to_plane(c.position()[None], ORIGIN)[0]
    nominal = nominal_path(rig.model_dir, here, goal)
    dog = nominal.x[len(nominal.x) // 2]  # on the nominal path, half way
    c.publish_obstacles([codec.Detection("dog", to_base(dog, ORIGIN)[0], np.full(3, 0.01), id="dog_0")])
    assert wait_until(lambda: c.status["obstacles"] and c.status["obstacles"][0]["label"] == "dog", 3), c.status
    assert c.status["obstacles"][0]["class"] == load_catalogue(planar_model_dir).default_name == "cat"
    end, path = rig.go(goal)
    assert end["state"] == "holding", (end, rig.logs())
    model = read_model(planar_model_dir)
    scene = Scene(start=tuple(here), goal=tuple(goal), duration=nominal_duration(model, here, goal, 0.5),
                  obstacles=({"class": "dog", "position": tuple(dog), "size": (0.01, 0.01, 0.01)},))
    predicted = plan(model, scene, load_catalogue(planar_model_dir))
    assert predicted.classes == ("cat",)
    executed = float(np.min(np.linalg.norm(path - dog, axis=1)))
    assert executed == pytest.approx(float(predicted.clearances[0]), rel=0.20)
    assert "unknown obstacle class 'dog'" in rig.ctl.log_text()


def _junk(rng: random.Random, decode, n: int) -> list[bytes]:
    out = []
    while len(out) < n:
        head = b"\x00\x01\x00\x00" if rng.random() < 0.5 else b""
        p = head + bytes(rng.randrange(256) for _ in range(rng.randrange(0, 120)))
        try:
            decode(p)
        except DecodeError:
            out.append(p)
    return out


@RERUN_ON_STALL
def test_random_bytes_on_every_subscribed_key_are_dropped_and_counted(rig):
    c = rig.client
    rng = random.Random(5)
    keys = {"measured_cp": ("PSM1/measured_cp", codec.decode_pose_stamped),
            "operating_state": ("PSM1/operating_state", codec.decode_operating_state),
            "obstacles": (OBSTACLES_KEY, codec.decode_detections),
            "goal": ("controller/goal", codec.decode_pose_stamped)}
    n = 100
    before = c.fresh_status()["dropped"]
    for key, decode in keys.values():
        for payload in _junk(rng, decode, n):
            c.put_raw(key, payload)
    assert wait_until(lambda: all(c.status["dropped"][t] - before[t] >= n for t in keys), 10, 0.1), c.status
    after = c.fresh_status()
    assert {t: after["dropped"][t] - before[t] for t in keys} == dict.fromkeys(keys, n)
    assert rig.ctl.alive() and after["state"] != "fault"
    assert "dropped malformed" in rig.ctl.log_text()
    # still obeying well-formed input
    c.publish_obstacles([])
    start = to_plane(c.position()[None], ORIGIN)[0]
    end, _ = rig.go(start + np.array([0.02, 0.0]))
    assert end["state"] == "holding", (end, rig.logs())


@NEVER_RERUN
def test_killing_the_simulator_stops_streaming_within_100_ms_and_a_restart_works(rig):
    c = rig.client
    start, goal = np.array([0.05, 0.05]), np.array([0.15, 0.10])
    rig.ready_at(start)
    c.send_goal(to_base(goal, ORIGIN)[0])
    assert c.wait_state(("moving",), 5) is not None
    time.sleep(0.4)
    n_servo = c.n_servo
    assert wait_until(lambda: c.n_servo > n_servo + 50, 2), ("the controller is not streaming", c.status, rig.logs())
    t_kill = time.monotonic()
    os.killpg(rig.sim.proc.pid, signal.SIGKILL)
    rig.sim.proc.wait(5)
    stopped = c.wait_state(("stopped",), 2)
    assert stopped is not None and "stale" in stopped["reason"], c.status
    time.sleep(0.3)
    assert c.last_servo - t_kill <= 0.100, f"servo_cp kept coming {1000 * (c.last_servo - t_kill):.0f} ms"
    n_servo = c.n_servo
    time.sleep(0.3)
    assert c.n_servo == n_servo  # and nothing since
    # a new simulator on the same port: the controller reconnects; a new goal works again
    rig.sim.cleanup()
    rig.sim = SimProcess(port=rig.sim_port).start()
    assert wait_until(lambda: c.status["measured_cp_age_ms"] is not None and c.status["measured_cp_age_ms"] < 20,
                      60), (c.status, rig.logs())
    assert c.status["state"] == "stopped"  # no motion without a new goal
    rig.ready_at(start, home=True)
    end, path = rig.go(goal)
    assert end["state"] == "holding", (end, rig.logs())
    assert np.linalg.norm(path[-1] - goal) < 0.002


# ------------------------------------------------------------------------- wary goal / wary status


def wary_cli(rig, *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    """Run ``wary ARGS --connect <sim> --connect <controller>`` as its own process."""
    eps = ["--connect", loopback(rig.sim_port), "--connect", loopback(rig.ctl_port)]
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-m", "wary", *args, *eps], capture_output=True, text=True,
                          timeout=timeout, env=env)


@RERUN_ON_STALL
def test_wary_move_then_wary_goal_waits_for_the_arrival_and_wary_status_reports_it(rig):
    rig.client.publish_obstacles([])
    start = to_base(np.array([0.02, 0.02]), ORIGIN)[0]
    moved = wary_cli(rig, "move", *(f"{v:.6f}" for v in start), "--home", "--timeout", "30")
    assert moved.returncode == 0 and moved.stdout.startswith("at ["), moved
    assert np.linalg.norm(rig.client.position() - start) < 5e-4
    assert wait_until(lambda: rig.client.status["arm_problem"] == "", 5), rig.client.status
    goal = to_base(np.array([0.09, 0.07]), ORIGIN)[0]
    rig.mark()
    done = wary_cli(rig, "goal", *(f"{v:.6f}" for v in goal), "--wait", "--json", "--timeout", "30")
    end = json.loads(done.stdout) if done.stdout.strip() else {}
    if end:
        raise_if_starved(end, rig.client, rig.sim_before)
    assert done.returncode == 0, (done.stdout, done.stderr, rig.logs())
    assert end["state"] == "holding" and end["distance_to_goal_m"] < 0.002, end
    assert np.allclose(end["goal"], goal, atol=1e-6)
    line = wary_cli(rig, "status")
    assert line.returncode == 0 and line.stdout.startswith("holding; to goal "), line
    assert "servo lag 3.0 ms in use" in line.stdout and "loop " in line.stdout, line.stdout
    doc = wary_cli(rig, "status", "--json")
    assert doc.returncode == 0 and json.loads(doc.stdout)["state"] == "holding", doc


@pytest.mark.slow  # 9 s (four CLI processes): make test-all; a rejected goal in the control step is
# tests/test_service_control.py, wary goal as a process the test above (wary goal and wary status without a
# controller have no quicker test)
def test_wary_goal_reports_a_rejected_goal_and_a_missing_controller(rig):
    rig.ready_at([0.02, 0.02])
    off_plane = to_base(np.array([0.09, 0.07]), ORIGIN)[0] + np.array([0.0, 0.0, 0.02])
    done = wary_cli(rig, "goal", *(f"{v:.6f}" for v in off_plane), "--timeout", "20")
    assert done.returncode == 1 and "goal rejected:" in done.stderr and "off the task plane" in done.stderr, done
    far = wary_cli(rig, "move", "0", "0", "0.5", "--timeout", "2")  # out of reach: the arm stops short
    assert far.returncode == 1 and "not within 0.5 mm of the target after 2 s" in far.stderr, far
    alone = subprocess.run([sys.executable, "-m", "wary", "goal", "0", "0", "0", "--timeout", "1",
                            "--connect", loopback(free_tcp_port())], capture_output=True, text=True, timeout=60)
    assert alone.returncode == 1 and "no controller/status within 1 s" in alone.stderr, alone
    nobody = subprocess.run([sys.executable, "-m", "wary", "status", "--timeout", "1", "--connect",
                             loopback(free_tcp_port())], capture_output=True, text=True, timeout=60)
    assert nobody.returncode == 1 and "wary status: no controller/status within 1 s" in nobody.stderr, nobody
