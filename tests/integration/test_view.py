"""``wary view`` as a process beside ``wary sim`` and ``wary run``: the Foxglove WebSocket protocol, the MCAP log,
and ``controller/plan`` on the wire.

One simulator (the cat/chair scene, ground truth on ``scene/obstacles``), one controller and one view
(``--mcap``) run for the module; a test client homes the arm, moves it to the scene's start and sends
the goal, recording ``controller/plan`` and ``PSM1/servo_cp`` as they cross Zenoh, while a WebSocket
client (the ``websockets`` library) subscribes to every channel the view advertises.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from wary.controller.client.controller import ControllerClient, wait_until
from wary.controller.client.processes import WaryProcess, free_tcp_port, loopback
from wary.controller.formats.plane import to_base
from wary.controller.formats.scene import load_scene
from wary.controller.model.files import read_model
from wary.controller.service.settings import ServiceSettings
from wary.controller.tasks.demo import APPROACH_HEIGHT, DEMO_PLANE_ORIGIN
from wary.controller.view.mcap_file import partial_path
from wary.controller.wire import codec, keys

from tests.support.foxglove_client import FoxgloveClient, protobuf_class, protobuf_class_of
from tests.support.paths import SCENES
from tests.support.service_rig import LoadStall, raise_if_starved

pytestmark = pytest.mark.integration

ORIGIN = np.array(DEMO_PLANE_ORIGIN)
TOPICS = {"/tf": "foxglove.FrameTransforms", "/wary/scene": "foxglove.SceneUpdate", "/wary/reward": "foxglove.Grid",
          "/wary/status": "wary.ControllerStatus"}


class WireRecorder:
    """Keeps every ``controller/plan`` and ``PSM1/servo_cp`` payload with its arrival time."""

    def __init__(self, session):
        self._lock = threading.Lock()
        self.plans: list[tuple[float, bytes]] = []
        self.servo: list[bytes] = []
        self._subs = [session.declare_subscriber(keys.key(None, keys.CONTROLLER_PLAN), self._on_plan),
                      session.declare_subscriber(keys.key("PSM1", keys.SERVO_CP), self._on_servo)]

    def _on_plan(self, sample) -> None:
        with self._lock:
            self.plans.append((time.monotonic(), sample.payload.to_bytes()))

    def _on_servo(self, sample) -> None:
        with self._lock:
            self.servo.append(sample.payload.to_bytes())

    def close(self) -> None:
        for s in self._subs:
            s.undeclare()


class Setup:
    def __init__(self, model_dir, tmp):
        self.model_dir = model_dir
        self.scene = load_scene(SCENES / "cat_chair.yaml")
        self.sim_port, self.ctl_port, self.view_port = free_tcp_port(), free_tcp_port(), free_tcp_port()
        self.mcap = tmp / "view.mcap"
        po = [str(v) for v in DEMO_PLANE_ORIGIN]
        self.sim = WaryProcess("sim", "--scene", str(SCENES / "cat_chair.yaml"), "--plane-origin", *po,
                               "--listen", loopback(self.sim_port), name="sim")
        self.ctl = WaryProcess("run", "--model", str(model_dir), "--plane-origin", *po,
                               "--listen", loopback(self.ctl_port), "--connect", loopback(self.sim_port), name="run")
        self.view = self.view_process(self.view_port, self.mcap)
        self.client: ControllerClient | None = None

    def view_process(self, port: int, mcap) -> WaryProcess:
        return WaryProcess("view", "--connect", loopback(self.sim_port), "--connect", loopback(self.ctl_port),
                           "--port", str(port), "--mcap", str(mcap), "--model", str(self.model_dir), name="view")

    def logs(self) -> str:
        return "\n".join(f"--- {p.args[0]} ---\n{p.log_text()[-2500:]}" for p in (self.view, self.ctl, self.sim))

    def start(self) -> Setup:
        for p in (self.sim, self.ctl, self.view):
            p.start()
        self.client = ControllerClient([loopback(self.sim_port), loopback(self.ctl_port)])
        assert wait_until(lambda: self.client.pose is not None and self.client.status is not None, 60), self.logs()
        assert wait_until(lambda: "open Foxglove on ws://" in self.view.log_text(), 60), self.logs()
        return self

    def ready(self) -> None:
        c = self.client
        s = c.state
        if s is None or s.state != "ENABLED" or not s.is_homed:
            assert c.enable_and_home(30), self.logs()
        start = to_base(np.array(self.scene.start), ORIGIN)[0]
        for target in (start + np.array([0.0, 0.0, APPROACH_HEIGHT]), start):
            assert c.move_to(target, 5e-4, 30), self.logs()
        assert wait_until(lambda: c.status["arm_problem"] == "", 5), c.status

    def go(self) -> tuple[float, float, dict]:
        """Send the scene's goal; (monotonic time sent, time the motion ended, the final status)."""
        c = self.client
        before = c.sim_status or c.fresh_sim_status(2.5)  # none yet right after the start: the next
        t0 = time.monotonic()
        c.send_goal(to_base(np.array(self.scene.goal), ORIGIN)[0])
        assert c.wait_state(("moving",), 5) is not None, self.logs()
        end = c.wait_state(("holding", "stopped", "fault"), 30)
        assert end is not None, self.logs()
        raise_if_starved(end, c, before)
        return t0, time.monotonic(), end

    def stop(self) -> None:
        if self.client is not None:
            self.client.close()
        for p in (self.view, self.ctl, self.sim):
            p.cleanup()


@pytest.fixture(scope="module")
def run(planar_model_dir, tmp_path_factory):
    """The setup after one goal: the WebSocket client's messages, the wire recording, the MCAP file."""
    setup = Setup(planar_model_dir, tmp_path_factory.mktemp("view")).start()
    fx = recorder = None
    try:
        fx = FoxgloveClient(setup.view_port).start()
        assert wait_until(lambda: len(fx.channels) >= 4 or fx.error is not None, 20), (fx.error, setup.logs())
        recorder = WireRecorder(setup.client.session)
        for attempt in range(3):  # the simulator starved (LoadStall, with its evidence): again
            setup.ready()
            try:
                t0, t1, end = setup.go()
                break
            except LoadStall:
                if attempt == 2:
                    raise
        time.sleep(0.5)
        recorder.close()
        fx.close()
        view_code = setup.view.stop()  # SIGTERM: the view finishes its MCAP file
        yield {"setup": setup, "fx": fx, "recorder": recorder, "t0": t0, "t1": t1, "end": end,
               "view_code": view_code, "view_log": setup.view.log_text()}
    finally:
        if fx is not None:
            fx.close()
        setup.stop()


def scene_messages(fx: FoxgloveClient):
    cls = protobuf_class(fx.channels["/wary/scene"])
    return [(t, cls.FromString(p)) for t, p in fx.messages.get("/wary/scene", [])]


def test_the_view_advertises_four_topics_and_a_subscription_gets_obstacles_plan_and_status(run):
    fx, end = run["fx"], run["end"]
    assert end["state"] == "holding", (end, run["setup"].logs())
    assert fx.error is None, fx.error
    assert fx.subprotocol in ("foxglove.sdk.v1", "foxglove.websocket.v1")
    assert {t: ch["schemaName"] for t, ch in fx.channels.items()} == TOPICS
    assert fx.channels["/wary/status"]["encoding"] == "json"
    assert json.loads(fx.channels["/wary/status"]["schema"])["title"] == "wary.ControllerStatus"
    assert all(fx.channels[t]["encoding"] == "protobuf" for t in TOPICS if t != "/wary/status")

    updates = scene_messages(fx)
    obstacles, plans_during_goal = {}, []
    for t, msg in updates:
        for e in msg.entities:
            meta = {kv.key: kv.value for kv in e.metadata}
            if e.id.startswith("obstacle/"):
                obstacles[e.id] = meta
                assert e.frame_id == "PSM1_base"
            if e.id == "plan" and run["t0"] <= t <= run["t1"] + 0.5:
                plans_during_goal.append(e)
    # the simulator's ids are <class>_<index>; each obstacle carries its class, geometry and keep-out zone
    assert {i: m["class"] for i, m in obstacles.items()} == {"obstacle/cat_0": "cat", "obstacle/chair_1": "chair"}
    assert all(float(m["margin_m"]) > 0 for m in obstacles.values())
    assert len(plans_during_goal) >= 10, len(plans_during_goal)
    horizon = read_model(run["setup"].model_dir).settings.horizon
    assert all(len(e.lines[0].points) == horizon + 1 for e in plans_during_goal)
    ids = {e.id for _, msg in updates for e in msg.entities}
    assert {"instrument", "nominal", "trail"} <= ids

    statuses = [json.loads(p) for p in fx.received("/wary/status")]
    assert statuses and all(isinstance(s, dict) and "state" in s for s in statuses)
    assert "moving" in {s["state"] for s in statuses}

    grid_cls = protobuf_class(fx.channels["/wary/reward"])
    grids = [grid_cls.FromString(p) for p in fx.received("/wary/reward")]
    assert grids, "no reward field"
    g = grids[-1]
    assert g.frame_id == "PSM1_base" and [f.name for f in g.fields] == ["reward", "obstacle_reward"]
    rows = len(g.data) // g.row_stride
    values = np.frombuffer(g.data, "<f4").reshape(rows, g.column_count, 2)
    assert np.all(np.isfinite(values)) and values[..., 1].min() < 0  # the obstacles' terms are there

    tf_cls = protobuf_class(fx.channels["/tf"])
    tf = tf_cls.FromString(fx.received("/tf")[-1]).transforms[0]
    assert (tf.parent_frame_id, tf.child_frame_id) == ("PSM1_base", "tool")


TRACKING = ServiceSettings().max_tracking_error  # m, as the controller of these tests runs


def test_controller_plan_decodes_in_the_arm_frame_with_h_plus_1_points_from_the_setpoint(run):
    plans = [(t, codec.decode_path(p)) for t, p in run["recorder"].plans]
    servo = {}
    for p in run["recorder"].servo:
        msg = codec.decode_pose_stamped(p)
        servo[msg.stamp] = msg.position
    settings = read_model(run["setup"].model_dir).settings
    horizon, dt, vmax = settings.horizon, settings.dt, float(np.max(settings.limits.vel))
    assert len(plans) >= 20
    matched = 0
    for _, plan in plans:
        assert plan.frame_id == "PSM1_base"
        assert plan.positions.shape == (horizon + 1, 3)
        setpoint = servo.get(plan.stamp)  # the servo_cp of the same tick carries the same stamp
        if setpoint is not None:
            matched += 1
            assert np.linalg.norm(plan.positions[0] - setpoint) < 1e-3
            # the horizon follows on: the solve starts from the estimate, which the tracking check keeps
            # within max_tracking_error of the commands (a starved simulator's arm lags by that much)
            assert np.linalg.norm(plan.positions[1] - setpoint) <= vmax * dt + TRACKING + 1e-3
            steps = np.linalg.norm(np.diff(plan.positions[1:], axis=0), axis=1)
            assert np.all(steps <= np.linalg.norm(settings.limits.vel) * dt + 5e-4), steps  # within the speed limit
    assert matched >= 0.9 * len(plans), (matched, len(plans))
    gaps = np.diff([p.stamp for _, p in plans])
    assert np.median(gaps) == pytest.approx(0.05, rel=0.1)  # 20 Hz while moving


def test_the_mcap_log_has_every_topic_in_time_order_and_the_plans_of_the_wire(run):
    from mcap.reader import make_reader

    assert run["view_code"] == 0, run["view_log"]
    setup = run["setup"]
    assert setup.mcap.is_file() and not partial_path(setup.mcap).exists()
    wire = {p.stamp: p for p in (codec.decode_path(b) for _, b in run["recorder"].plans)}
    with open(setup.mcap, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert {c.topic for c in summary.channels.values()} == set(TOPICS)
        counts = {summary.channels[i].topic: n for i, n in summary.statistics.channel_message_counts.items()}
        assert all(counts.get(t, 0) > 0 for t in TOPICS), counts
        last, compared = 0, 0
        scene_cls = None
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            assert message.log_time >= last
            last = message.log_time
            if channel.topic != "/wary/scene":
                continue
            scene_cls = scene_cls or protobuf_class_of(schema.name, schema.data)
            for e in scene_cls.FromString(message.data).entities:
                if e.id != "plan":
                    continue
                stamp = float({kv.key: kv.value for kv in e.metadata}["stamp"])
                plan = wire.get(stamp)
                assert plan is not None, stamp
                points = np.array([[p.x, p.y, p.z] for p in e.lines[0].points])
                assert np.array_equal(points, plan.positions)
                compared += 1
    assert compared >= 10


@pytest.mark.slow  # 9 s: make test-all; the partial log, renamed when done, never overwritten: test_view_parts.py
def test_a_killed_view_leaves_a_readable_partial_log_and_a_restart_refuses_to_overwrite_it(run, tmp_path):
    from mcap.records import Message
    from mcap.stream_reader import StreamReader

    setup = run["setup"]
    for p in (setup.sim, setup.ctl):
        assert p.alive(), setup.logs()
    mcap = tmp_path / "killed.mcap"
    view = setup.view_process(free_tcp_port(), mcap).start()
    try:
        assert wait_until(lambda: "open Foxglove" in view.log_text(), 60), view.log_text()
        time.sleep(3.0)  # several flushes of status, scene and /tf
        view.signal(signal.SIGKILL)
        view.proc.wait(10)
    finally:
        view.cleanup()
    partial = partial_path(mcap)
    assert partial.is_file() and not mcap.exists()
    topics, n = set(), 0
    with open(partial, "rb") as f:
        channels = {}
        try:
            for record in StreamReader(f, record_size_limit=None).records:
                if hasattr(record, "topic") and hasattr(record, "message_encoding"):
                    channels[record.id] = record.topic
                elif isinstance(record, Message):
                    n += 1
                    topics.add(channels[record.channel_id])
        except Exception:  # the unfinished chunk the kill cut off
            pass
    assert n > 0 and {"/tf", "/wary/scene", "/wary/status"} <= topics, (n, topics)
    size = partial.stat().st_size
    again = subprocess.run([sys.executable, "-m", "wary", "view", "--port", "0", "--mcap", str(mcap)],
                           capture_output=True, text=True, timeout=60)
    assert again.returncode == 2, again.stdout + again.stderr
    assert str(partial) in again.stderr and "--mcap" in again.stderr
    assert partial.stat().st_size == size and not mcap.exists()


def test_wary_sim_prints_the_line_that_opens_the_view():
    port = free_tcp_port()
    proc = subprocess.run([sys.executable, "-m", "wary", "sim", "--listen", f"tcp/0.0.0.0:{port}", "--duration", "0.5"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (f"live view: wary view --connect tcp/127.0.0.1:{port}, then open Foxglove on ws://localhost:8765"
            in proc.stdout)
