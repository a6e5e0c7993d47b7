"""Teaching end to end: demonstrations recorded from ``wary sim`` by ``wary record`` are learned by ``wary learn``."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from wary.controller.model.files import read_model
from wary.sim.launch import SimProcess

from tests.support.recorder import Recorder
from tests.support.sim_harness import ArmClient, wait_until

pytestmark = pytest.mark.integration

PLANE = [-0.05, -0.05, -0.15]


def _scene(tmp_path, name, obstacles):
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"start": [0.0, 0.05], "goal": [0.12, 0.05], "plane_origin": PLANE,
                                    "obstacles": obstacles}))
    return path


def _demonstrate(sim, scene, out, tmp_path, bump: float):
    """Record one 2-D demonstration while a 'person' streams an arc from start to goal."""
    client = ArmClient(sim.endpoint)
    try:
        assert client.wait_poses(1, timeout=30.0), sim.log_text()
        client.move(np.array(PLANE) + np.array([0.0, 0.05, 0.0]))
        time.sleep(1.5)
        rec = Recorder(tmp_path, "-o", str(out), "--duration", "2.5", "--scene", str(scene), "--connect", sim.endpoint)
        try:
            assert wait_until(rec.recording, 30.0), rec.text()
            time.sleep(0.2)
            a = client.position()
            for i in range(301):
                s = i / 300
                smooth = 10 * s**3 - 15 * s**4 + 6 * s**5
                client.servo(a + np.array([0.12 * smooth, bump * np.sin(np.pi * smooth), 0.0]))
                time.sleep(0.005)
            assert rec.wait() == 0, rec.text()
        finally:
            rec.stop()
    finally:
        client.close()


@pytest.mark.slow  # 20 s
def test_recorded_demonstrations_are_learned(tmp_path):
    out = tmp_path / "demos"
    free = _scene(tmp_path, "free", [])
    with_cat = _scene(tmp_path, "cat", [{"class": "cat", "position": [0.06, 0.06]}])
    for scene, bumps in ((free, (0.0, 0.002)), (with_cat, (-0.03,))):
        sim = SimProcess("--enabled", "--scene", str(scene))
        sim.start()
        try:
            for bump in bumps:
                _demonstrate(sim, scene, out, tmp_path, bump)
        finally:
            sim.cleanup()
    assert len(list(out.glob("*.yaml"))) == 3
    res = subprocess.run([sys.executable, "-m", "wary", "learn", str(out), "-o", str(tmp_path / "model"), "-q"],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    model = read_model(tmp_path / "model")
    assert model.dim == 2 and set(model.classes) == {"cat"}
