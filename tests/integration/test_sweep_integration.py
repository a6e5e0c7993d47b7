"""``wary sweep`` end to end: learn, the simulator and the controller as processes over Zenoh, two trials.

The controller (``wary run``) is what moves the arm while it sweeps: the orchestrator only lifts and
lowers the brush with ``move_cp`` between trials, places the objects and sends the goal.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

pytestmark = pytest.mark.integration


def test_two_sweeps_through_the_whole_stack(tmp_path):
    out = tmp_path / "trial.png"
    proc = subprocess.run(
        [sys.executable, "-m", "wary", "sweep", "--trials", "2", "--seed", "3", "--json", "--plot", str(out),
         "--cache-dir", str(tmp_path / "cache")],
        capture_output=True, text=True, timeout=240,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    doc = json.loads(proc.stdout)
    s = doc["summary"]
    assert s["trials"] == 2 and len(doc["trials"]) == 2
    assert s["trials_touching_vase"] == 0, doc["trials"]
    assert s["crumb_in_pan"] >= 1, doc["trials"]
    for t in doc["trials"]:
        assert not t["error"], t
        assert t["end_state"] in ("holding", "stopped"), t
        assert t["vase_displacement_m"]["vase_1"] < 1e-3
        # the crumb was swept: it is far from where it was placed
        assert np.linalg.norm(np.subtract(t["crumb_final"]["crumb_0"], t["placements"]["crumb_0"])) > 0.05, t
        assert t["min_vase_distance_m"] > 0.03  # the brush kept away from the vase
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and doc["figure"] == str(out)
    assert "learned" in proc.stderr  # the first run learned the model into the cache folder
