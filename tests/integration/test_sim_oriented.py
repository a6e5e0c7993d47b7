"""``wary sim --scene`` publishes each obstacle's orientation on scene/obstacles, as the scene gives it."""

from __future__ import annotations

import numpy as np
import pytest
from wary.sim.launch import SimProcess

from tests.support.sim_harness import ArmClient, wait_until

pytestmark = pytest.mark.integration

SCENE = """
start: [0.0, 0.0, -0.12]
goal: [0.05, 0.0, -0.12]
obstacles:
  - {class: plank, position: [0.03, 0.02, -0.12], size: [0.01, 0.06, 0.02], yaw: 30}
  - {class: can, position: [0.0, 0.03, -0.12], orientation: [0.0, 0.6, 0.0, 0.8]}
  - {class: ball, position: [0.02, -0.03, -0.12]}
"""


def test_the_simulator_publishes_the_scene_orientations(tmp_path):
    path = tmp_path / "oriented.yaml"
    path.write_text(SCENE)
    sim = SimProcess("--scene", str(path))
    sim.start()
    client = None
    try:
        client = ArmClient(sim.endpoint)
        assert wait_until(lambda: client.obstacles is not None, 30.0), sim.log_text()
        dets = client.obstacles.detections
        half = np.radians(30.0) / 2
        expected = [[0.0, 0.0, np.sin(half), np.cos(half)], [0.0, 0.6, 0.0, 0.8], [0.0, 0.0, 0.0, 1.0]]
        assert [d.class_id for d in dets] == ["plank", "can", "ball"]
        for d, q in zip(dets, expected, strict=True):
            np.testing.assert_allclose(d.orientation, q, atol=1e-12)
        np.testing.assert_allclose(dets[0].position, [0.03, 0.02, -0.12], atol=1e-12)
    finally:
        if client is not None:
            client.close()
        sim.cleanup()
