"""``wary record`` against ``wary sim`` (two processes and a client over Zenoh on loopback)."""

from __future__ import annotations

import os
import signal
import time
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from wary.controller.formats.demonstrations import load_demo_dir
from wary.controller.formats.plane import to_plane
from wary.controller.formats.scene import load_scene
from wary.sim.launch import SimProcess

from tests.support.recorder import Recorder
from tests.support.sim_harness import ArmClient, wait_until

pytestmark = pytest.mark.integration

SCENE = Path(str(resources.files("wary.sim").joinpath("scenes", "two_walls.yaml")))


@pytest.fixture(scope="module")
def sim():
    proc = SimProcess("--enabled", "--scene", str(SCENE))
    proc.start()
    try:
        yield proc
    finally:
        proc.cleanup()


@pytest.fixture(scope="module")
def client(sim):
    c = ArmClient(sim.endpoint)
    try:
        assert c.wait_poses(1, timeout=30.0), f"simulator never published:\n{sim.log_text()}"
        yield c
    finally:
        c.close()


def stream_line(client: ArmClient, delta, seconds: float = 0.8) -> tuple[np.ndarray, np.ndarray]:
    a = client.position()
    b = a + np.asarray(delta)
    n = int(seconds / 0.005)
    for i in range(n + 1):
        client.servo(a + (b - a) * i / n)
        time.sleep(0.005)
    return a, b


def test_record_2d_demonstration_with_scene_obstacles(sim, client, tmp_path):
    out = tmp_path / "demos"
    rec = Recorder(
        tmp_path,
        "-o",
        str(out),
        "--duration",
        "2.0",
        "--scene",
        str(SCENE),
        "--connect",
        sim.endpoint,
    )
    try:
        assert wait_until(rec.recording, 30.0), rec.text()
        time.sleep(0.2)
        a, b = stream_line(client, [0.02, 0.01, 0.0])
        assert rec.wait() == 0, rec.text()
    finally:
        rec.stop()
    (demo,) = load_demo_dir(out)
    scene = load_scene(SCENE)
    assert demo.name == "demo_001" and demo.dim == 2
    assert [o.class_name for o in demo.obstacles] == ["marker"]
    np.testing.assert_allclose(demo.obstacles[0].position, scene.obstacles[0].position, atol=1e-9)
    # the trajectory is the streamed line, projected onto the scene plane
    a2, b2 = to_plane(np.array([a, b]), scene.plane_origin)
    np.testing.assert_allclose(demo.x[0], a2, atol=5e-4)
    np.testing.assert_allclose(demo.x[-1], b2, atol=1e-3)
    assert demo.t[0] == 0.0 and np.all(np.diff(demo.t) > 0)
    assert 0.5 < demo.duration < 2.0  # trimmed to the motion


def test_record_3d_until_ctrl_c(sim, client, tmp_path):
    out = tmp_path / "demos3"
    rec = Recorder(
        tmp_path, "-o", str(out), "--dims", "3", "--name", "reach", "--connect", sim.endpoint
    )
    try:
        assert wait_until(rec.recording, 30.0), rec.text()
        _, b = stream_line(client, [-0.01, 0.0, -0.01], seconds=0.5)
        time.sleep(0.2)
        os.killpg(rec.proc.pid, signal.SIGINT)
        assert rec.wait() == 0, rec.text()
    finally:
        rec.stop()
    (demo,) = load_demo_dir(out)
    assert demo.name == "reach" and demo.dim == 3 and demo.frame == "PSM1_base"
    assert len(demo.obstacles) == 1 and len(demo.obstacles[0].position) == 3
    np.testing.assert_allclose(demo.x[-1], b, atol=1e-3)
    assert not list(out.glob(".*.tmp"))  # no temporary files left behind


def test_record_fails_clearly_without_an_arm(tmp_path):
    from wary.sim.launch import free_tcp_port

    rec = Recorder(
        tmp_path,
        "-o",
        str(tmp_path / "none"),
        "--wait",
        "0.5",
        "--connect",
        f"tcp/127.0.0.1:{free_tcp_port()}",
    )
    code = rec.wait()
    assert code == 2
    assert "no measured_cp arrived on PSM1/measured_cp" in rec.text()
    assert not (tmp_path / "none").exists() or not list((tmp_path / "none").iterdir())
