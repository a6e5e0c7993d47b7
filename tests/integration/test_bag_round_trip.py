"""sim -> bag -> import -> learn -> plan, in 3-D: a teaching session recorded the way a ROS user records it.

``wary sim`` serves the wire contract; a "person" streams ``servo_cp`` along the 3-D demonstrator's paths,
resting between demonstrations and bringing the tool back; a recorder subscribed to
``PSM1/measured_cp`` and ``scene/obstacles`` writes the samples' CDR bytes into a rosbag2 bag with
``rosbags`` (what ``ros2 bag record /PSM1/measured_cp /scene/obstacles`` stores behind
zenoh-bridge-ros2dds); ``wary import`` cuts the bags, ``wary learn`` learns them, ``wary plan`` plans a
scene with the learned class.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import threading
import time
from typing import ClassVar

import numpy as np
import pytest
import yaml
import zenoh
from wary.controller.formats.demonstrations import load_demo_dir
from wary.controller.wire import codec, keys
from wary.controller.wire.session import zenoh_config
from wary.sim.demonstrator import Demonstrator, Response, spatial_board
from wary.sim.launch import SimProcess

from tests.support.bags import write_bag
from tests.support.paths import SPATIAL
from tests.support.sim_harness import ArmClient

pytestmark = [pytest.mark.integration, pytest.mark.slow]  # 40-50 s: WARY_SLOW_TESTS=1

VASE = np.array([-0.004, 0.002, -0.142])  # under the middle of the reach


class BagRecorder:
    """Subscribes to the arm's pose and the obstacles; keeps (received s, CDR bytes) per topic."""

    TOPICS: ClassVar[dict[str, tuple[str, str]]] = {
        "/PSM1/measured_cp": (keys.key("PSM1", keys.MEASURED_CP), codec.POSE_STAMPED),
        "/scene/obstacles": (keys.key(None, keys.SCENE_OBSTACLES), codec.DETECTION3D_ARRAY)}

    def __init__(self, endpoint: str):
        self.session = zenoh.open(zenoh_config(connect=[endpoint], mode="peer"))
        self.lock = threading.Lock()
        self.messages: dict[str, list] = {t: [] for t in self.TOPICS}
        self.subs = [self.session.declare_subscriber(key, self._callback(topic))
                     for topic, (key, _) in self.TOPICS.items()]

    def _callback(self, topic):
        def on_sample(sample):
            with self.lock:
                self.messages[topic].append((time.time(), sample.payload.to_bytes()))
        return on_sample

    def write(self, path, storage):
        with self.lock:
            topics = {t: (msgtype, list(self.messages[t])) for t, (_, msgtype) in self.TOPICS.items()}
        return write_bag(path, storage, topics)

    def close(self):
        for s in self.subs:
            s.undeclare()
        self.session.close()


def _stream(arm: ArmClient, path: np.ndarray, rate: float = 100.0) -> None:
    """Stream ``path`` (n, 3) as servo_cp, sample k at ``k / rate`` s (the demonstrator's samples are 100 Hz).

    Paced by the clock, not by sleeping per sample: on a loaded machine a late wake-up skips ahead
    instead of stretching the motion, so the hand never rests where it did not mean to."""
    t0 = time.monotonic()
    while True:
        k = int((time.monotonic() - t0) * rate)
        if k >= len(path):
            break
        arm.servo(path[k])
        time.sleep(0.004)
    arm.servo(path[-1])


def _rest(arm: ArmClient, p: np.ndarray, seconds: float) -> None:
    _stream(arm, np.repeat(p[None], int(seconds * 100), 0))


def _session(tmp_path, name, scene, person, obstacles, storage):
    """One recorded teaching session: two demonstrations with a return between them."""
    scene_file = tmp_path / f"{name}.yaml"
    scene_file.write_text(yaml.safe_dump(scene))
    sim = SimProcess("--enabled", "--at-start", "--scene", str(scene_file))
    sim.start()
    arm = recorder = None
    try:
        arm = ArmClient(sim.endpoint)
        assert arm.wait_poses(10, timeout=60), sim.log_text()
        recorder = BagRecorder(sim.endpoint)
        time.sleep(0.5)
        start = arm.position()
        _rest(arm, start, 1.5)
        for k in range(2):
            _, x = person.demonstrate(obstacles)
            x = x - x[0] + start
            _stream(arm, x)
            _rest(arm, x[-1], 1.5)
            if k == 0:  # the person brings the tool back for the next demonstration, over the objects
                s = np.linspace(0, 1, 250)
                smooth = (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
                lift = np.sin(np.pi * s)[:, None] * np.array([0.0, 0.0, 0.035])
                _stream(arm, x[-1] + (start - x[-1]) * smooth + lift)
                _rest(arm, start, 1.5)
        return recorder.write(tmp_path / f"{name}_bag", storage)
    finally:
        if recorder is not None:
            recorder.close()
        if arm is not None:
            arm.close()
        sim.cleanup()


def _wary(*args, timeout=900):
    return subprocess.run([sys.executable, "-m", "wary", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def test_a_3d_session_recorded_from_the_simulator_into_bags_is_imported_learned_and_planned(tmp_path):
    board = spatial_board()
    person = Demonstrator(board, {"vase": Response(0.025, 0.025)}, duration=3.5, seed=2)
    start, goal = board.start.tolist(), board.goal.tolist()
    free = _session(tmp_path, "free", {"start": start, "goal": goal}, person, [], "sqlite3")
    vase = _session(tmp_path, "vase", {"start": start, "goal": goal,
                                        "obstacles": [{"class": "vase", "position": VASE.tolist()}]},
                    person, [("vase", VASE)], "mcap")
    demos = tmp_path / "demos"
    # rests of 1.5 s, cut at 1 s: a loaded machine's hiccup in the streaming is not a rest
    res = _wary("import", free, vase, "-o", demos, "--rest-time", "1.0")
    assert res.returncode == 0, res.stdout + res.stderr
    assert res.stdout.count("a return to where the previous demonstration started") == 2, res.stdout
    loaded = load_demo_dir(demos)
    assert [d.name for d in loaded] == ["free_bag_01", "free_bag_02", "vase_bag_01", "vase_bag_02"]
    for d in loaded:
        assert d.dim == 3 and d.frame == "PSM1_base" and 2.5 < d.duration < 4.5, (d.name, d.duration)
        assert np.linalg.norm(d.x[-1] - d.x[0]) > 0.15
    assert [len(d.obstacles) for d in loaded] == [0, 0, 1, 1]
    sim_vase = loaded[2].obstacles[0]  # as the simulator published it: its position and its 1 cm box
    assert sim_vase.class_name == "vase" and np.allclose(sim_vase.position, VASE, atol=1e-6)
    assert sim_vase.size is not None and np.allclose(sim_vase.size, 0.01)

    # the user's vase class beside the demonstrations (the spatial example's), then learn and plan
    shutil.copytree(SPATIAL / "demos" / "obstacle_classes", demos / "obstacle_classes")
    res = _wary("learn", demos, "-o", tmp_path / "model")
    assert res.returncode == 0, res.stderr[-3000:]
    assert "vase (repel)" in res.stderr
    scene = tmp_path / "heldout.yaml"
    moved = VASE + np.array([0.006, -0.004, 0.0])
    scene.write_text(yaml.safe_dump({"start": start, "goal": goal,
                                     "obstacles": [{"class": "vase", "position": moved.tolist()}]}))
    res = _wary("plan", scene, "--model", tmp_path / "model", "-o", tmp_path / "path.csv")
    assert res.returncode == 0, res.stdout + res.stderr
    rows = np.loadtxt(tmp_path / "path.csv", delimiter=",", skiprows=1)
    path = rows[:, 1:4]
    demonstrated = np.mean([np.min(np.linalg.norm(d.x - np.array(d.obstacles[0].position), axis=1))
                            for d in loaded[2:]])
    planned = float(np.min(np.linalg.norm(path - moved, axis=1)))
    assert abs(planned - demonstrated) <= 0.25 * demonstrated, (planned, demonstrated)
    assert np.linalg.norm(path[-1] - np.array(goal)) < 0.002
