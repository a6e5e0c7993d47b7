"""A cluttered perception stream against the real processes: ``wary sim`` + ``wary run`` on loopback.

A detector publishes 300 detections at 10 Hz, every one at least 30 cm outside the model's workspace
(tests/support/clutter.py): the controller reaches the goal, none of them enters the check and at most
16 the solver, and it says what it did with them in ``controller/status`` (``perception``); the stream
restarts during the motion are printed (their rate is bench/clutter.py's figure, not an assertion).
Then a chair appears just ahead of the moving tool among the same 300: the FCL check stops the motion for it.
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

@RERUN_ON_STALL
def test_300_far_detections_at_10_hz_are_culled_and_a_near_one_among_them_stops(planar_model_dir):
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
        # Stream restarts (10 ms without a tick) are timing, which belongs in bench/clutter.py: on this
        # 2-core machine, idle, one run of this test had 1 restart in its motion. Printed for the reader.
        print(f"stream restarts during the motion with 300 far detections: {status['counts']['restarts'] - restarts}; "
              f"load average {os.getloadavg()[0]:.1f}; loop {status['loop']['run']}")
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
