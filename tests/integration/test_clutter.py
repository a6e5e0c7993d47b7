"""A cluttered perception stream against the real processes: ``wary sim`` + ``wary run`` on loopback.

A detector publishes 300 detections at 10 Hz, every one at least 30 cm outside the model's workspace
(tests/support/clutter.py): the controller reaches the goal without a stream restart, and says what
it did with them in ``controller/status`` (``perception``). Then a chair appears just ahead of the
moving tool among the same 300: the FCL check stops the motion for it.
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest
from wary.controller.client.controller import wait_until
from wary.controller.formats.plane import to_base
from wary.controller.formats.scene import load_scene
from wary.controller.model.files import read_model
from wary.controller.wire import codec

from tests.support.clutter import ClutterPublisher, far_detections
from tests.support.paths import SCENES
from tests.support.service_rig import OBSTACLES_KEY, ORIGIN, RERUN_ON_STALL, Rig

pytestmark = pytest.mark.integration

def _no_restart(restarts: int, loop: dict) -> None:
    """No stream restart during the motion: a failure whatever the machine's load.

    A restart is a loop that did not tick for 10 ms. A restart is this test's subject (clutter must not
    cost the loop its period), so it is never a reason to rerun; the load average goes into the message
    for whoever reads the failure (on this 2-core machine under another session's load, 1-minute load
    10-15, runs without any detection restarted too: bench/clutter.py, README Benchmarks).
    """
    if restarts == 0:
        return
    load = os.getloadavg()[0]
    raise AssertionError(f"{restarts} stream restart(s) with 300 far detections; load average {load:.1f} "
                         f"on {os.cpu_count()} cores; loop {loop}")


@RERUN_ON_STALL
def test_300_far_detections_at_10_hz_cost_no_restart_and_a_near_one_among_them_stops(planar_model_dir):
    scene = load_scene(SCENES / "cat_chair.yaml")
    # the scene's start, and a goal inside the workspace (not at its edge: the arrival is not what is tested)
    start, goal = np.array(scene.start, float), np.array([0.15, 0.10])
    lim = read_model(planar_model_dir).settings.limits
    far = far_detections(lim.lower, lim.upper, 300, np.random.default_rng(11), plane_origin=ORIGIN)
    rig = Rig(planar_model_dir)
    pub = None
    try:
        rig.start()
        c = rig.client
        rig.ready_at(start, home=True)
        pub = ClutterPublisher(c.session, OBSTACLES_KEY, far, rate=10.0).start()
        assert wait_until(lambda: (c.status.get("perception") or {}).get("read") == 300, 5), c.status
        restarts = c.status["counts"]["restarts"]
        end, path = rig.go(goal)
        assert end["state"] == "holding", (end["reason"], c.status["loop"], c.status["counts"], rig.logs())
        assert np.linalg.norm(path[-1] - goal) < 2e-3
        status = c.fresh_status(3.0)
        _no_restart(status["counts"]["restarts"] - restarts, status["loop"]["run"])
        p = status["perception"]
        assert (p["received"], p["read"], p["in_check"], p["truncated"]) == (300, 300, 0, 0), p
        assert p["culled"] + p["in_solver"] == 300 and p["in_solver"] <= 16
        assert status["dropped"]["obstacles"] == 0

        # back toward the start; once moving, a chair appears 12 mm ahead of the tool among the 300
        c.send_goal(to_base(start, ORIGIN)[0])
        assert c.wait_state(("moving",), 5) is not None, rig.logs()
        assert wait_until(lambda: c.status["progress_s"] is not None and c.status["progress_s"] > 0.4, 5)
        here = c.position()[:2] - ORIGIN[:2]
        ahead = here + 0.012 * (start - here) / np.linalg.norm(start - here)
        pub.set_near([codec.Detection("chair", to_base(ahead, ORIGIN)[0], np.zeros(3), id="in_the_way")])
        t0 = time.monotonic()
        assert wait_until(lambda: "protective stop" in (c.status["reason"] or ""), 3), (c.status, rig.logs())
        assert "'chair'" in c.status["reason"] and time.monotonic() - t0 < 1.0
        assert c.status["perception"]["read"] == 301 and c.status["perception"]["in_check"] == 1
    finally:
        if pub is not None:
            pub.close()
        rig.stop()
