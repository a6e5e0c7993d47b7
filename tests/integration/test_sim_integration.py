"""``wary sim`` in its own process, driven by a plain Zenoh client over loopback."""

from __future__ import annotations

import os
import random
import signal
import time

import numpy as np
import pytest
from wary.controller.wire import codec
from wary.controller.wire.errors import DecodeError
from wary.sim.launch import SimProcess

from tests.support.sim_harness import ArmClient, wait_until

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def sim():
    proc = SimProcess()
    proc.start()
    try:
        yield proc
    finally:
        proc.cleanup()


@pytest.fixture(scope="module")
def client(sim):
    c = ArmClient(sim.endpoint)
    try:
        assert c.wait_poses(1, timeout=30.0), (
            f"simulator never published measured_cp:\n{sim.log_text()}"
        )
        yield c
    finally:
        c.close()


def distance_to_segment(p, a, b):
    ab = b - a
    s = np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + s * ab)))


def test_starts_disabled_and_publishes_measured_cp_at_100_hz_or_more(client):
    assert wait_until(lambda: client.state is not None, 3.0)
    if client.status is None or client.status["received"]["state_command"] == 0:
        assert client.state.state == "DISABLED" and not client.state.is_homed
    start = client.n_poses()
    assert wait_until(lambda: client.n_poses() >= start + 300, 10.0)
    msgs = client.poses_since(start)
    assert all(m.frame_id == "PSM1_base" for m in msgs)
    stamps = np.array([m.stamp for m in msgs])
    assert np.all(np.diff(stamps) > 0)
    rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])  # on the sender's clock
    assert rate >= 100.0, rate


def test_streamed_1cm_servo_move_is_followed_within_1mm(client):
    client.enable_and_home()
    a = client.position()
    b = a + np.array([0.01, 0.0, 0.0])
    start = client.n_poses()
    for i in range(201):  # 1 cm over about 1 s, streamed at about 200 Hz
        client.servo(a + (b - a) * i / 200)
        time.sleep(0.005)
    for _ in range(20):  # keep the last setpoint alive while the arm settles
        client.servo(b)
        time.sleep(0.005)
    client.wait_poses(20)
    path = [np.array(m.position) for m in client.poses_since(start)]
    assert max(distance_to_segment(p, a, b) for p in path) < 1e-3
    assert np.linalg.norm(client.position() - b) < 1e-3
    assert np.linalg.norm(path[len(path) // 2] - a) > 1e-3  # it moved while streaming


def test_holds_after_100ms_of_silence(client):
    client.enable_and_home()
    here = client.position()
    far = here + np.array([0.0, 0.08, 0.0])
    client.servo(far)  # one far setpoint, then silence
    time.sleep(0.6)
    start = client.n_poses()
    time.sleep(0.3)
    held = [np.array(m.position) for m in client.poses_since(start)]
    assert len(held) > 10
    spread = max(np.linalg.norm(p - held[0]) for p in held)
    assert spread < 1e-5  # stationary
    assert np.linalg.norm(held[0] - here) > 1e-3  # it did start moving ...
    assert np.linalg.norm(held[0] - far) > 0.02  # ... and stopped well short of the goal
    assert client.state.state == "ENABLED"
    assert client.fresh_status()["mode"] == "hold"


def test_move_cp_reaches_goal_without_streaming(client):
    client.enable_and_home()
    goal = client.position() + np.array([-0.02, 0.01, -0.01])
    client.move(goal)
    assert wait_until(lambda: np.linalg.norm(client.position() - goal) < 1e-4, 10.0), (
        client.position()
    )
    assert wait_until(lambda: client.state is not None and not client.state.is_busy, 5.0)


def _rejected(decode, payload: bytes) -> bool:
    try:
        decode(payload)
    except DecodeError:
        return True
    return False


def test_random_payloads_are_dropped_and_counted(sim, client):
    rng = random.Random(1234)
    servo_junk, command_junk = [], []
    while len(servo_junk) < 200:
        n = rng.randrange(0, 120)
        head = b"\x00\x01\x00\x00" if rng.random() < 0.5 else b""
        p = head + bytes(rng.randrange(256) for _ in range(n))
        if _rejected(codec.decode_pose_stamped, p):
            servo_junk.append(p)
    while len(command_junk) < 200:
        n = rng.randrange(0, 60)
        head = b"\x00\x01\x00\x00" if rng.random() < 0.5 else b""
        p = head + bytes(rng.randrange(256) for _ in range(n))
        if _rejected(codec.decode_string_stamped, p):
            command_junk.append(p)
    before = client.fresh_status()
    for a, b in zip(servo_junk, command_junk, strict=True):
        client.pub["servo_cp"].put(a)
        client.pub["state_command"].put(b)

    def counted():
        s = client.fresh_status()
        return (
            s["dropped"]["servo_cp"] - before["dropped"]["servo_cp"] >= 200
            and s["dropped"]["state_command"] - before["dropped"]["state_command"] >= 200
        )

    assert wait_until(counted, 10.0, period=0.2), client.status
    after = client.fresh_status()
    assert after["dropped"]["servo_cp"] - before["dropped"]["servo_cp"] == 200
    assert after["dropped"]["state_command"] - before["dropped"]["state_command"] == 200
    assert sim.alive()
    assert client.wait_poses(50, timeout=5.0)  # still publishing
    assert "dropped malformed servo_cp" in sim.log_text()
    # and still obeying well-formed commands
    client.command("disable")
    assert wait_until(lambda: client.state.state == "DISABLED", 5.0)


def test_clean_shutdown_on_sigterm(tmp_path):
    with SimProcess("--enabled", "--rate", "200") as proc:
        c = ArmClient(proc.endpoint)
        try:
            assert c.wait_poses(5, timeout=30.0), proc.log_text()
            assert wait_until(lambda: c.state is not None, 3.0)
            assert c.state.state == "ENABLED" and c.state.is_homed
        finally:
            c.close()
        os.killpg(proc.proc.pid, signal.SIGTERM)
        assert proc.proc.wait(10) == 0
        assert "stopped after" in proc.log_text()


def test_measured_js_setpoint_cp_and_obstacles_agree_with_measured_cp(client):
    from wary.controller.wire import keys
    from wary.sim import kinematics as kin

    got: dict = {}

    def keep(name, decode):
        return lambda sample: got.setdefault(name, decode(sample.payload.to_bytes()))

    subs = [
        client.session.declare_subscriber(
            keys.key("PSM1", keys.MEASURED_JS), keep("js", codec.decode_joint_state)
        ),
        client.session.declare_subscriber(
            keys.key("PSM1", keys.SETPOINT_CP), keep("sp", codec.decode_pose_stamped)
        ),
    ]
    try:
        assert wait_until(lambda: len(got) == 2, 5.0)
    finally:
        for s in subs:
            s.undeclare()
    js = got["js"]
    assert js.name == kin.JOINT_NAMES
    assert js.position.shape == (6,) and js.velocity.shape == (6,)
    assert got["sp"].frame_id == "PSM1_base"
    # with the arm at rest, FK of the measured joints is the measured pose
    start = client.n_poses()
    client.wait_poses(5)
    cp = client.poses_since(start)[-1]
    np.testing.assert_allclose(kin.tip_position(js.position), cp.position, atol=1e-4)
    # the empty default scene publishes an empty obstacle list
    assert wait_until(lambda: client.obstacles is not None, 3.0)
    assert client.obstacles.detections == () and client.obstacles.frame_id == "PSM1_base"
