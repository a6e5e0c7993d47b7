"""A lost link ends in a safe, reported state: ``kill -9`` of the router while ``servo_cp`` streams.

Real processes: ``wary router`` and ``wary sim`` (a client of it); the test streams ``servo_cp``
along a 3 cm line as a controller would and kills the router (SIGKILL) after 40 % of the setpoints.
The arm must stop short of the line's end and hold still (``mode: hold`` in ``PSM1/sim/status``),
the simulator must survive, and everything must resume once a router is back on the same port.
"""

from __future__ import annotations

import json
import os
import signal
import time

import numpy as np
import pytest
import zenoh
from wary.controller.wire import codec, keys
from wary.controller.wire.session import zenoh_config
from wary.sim.launch import free_tcp_port, wait_until

from tests.support.deploy_harness import Inbox, WaryProcess, settle

pytestmark = pytest.mark.integration


def test_router_killed_mid_motion_leaves_the_arm_holding_and_links_recover(tmp_path):
    port = free_tcp_port()
    ep = f"tcp/127.0.0.1:{port}"
    procs = []
    session = None
    try:
        router = WaryProcess("router", "--listen", ep, cwd=tmp_path).start()
        procs.append(router)
        router.wait_for("listening on")
        sim = WaryProcess("sim", "--connect", ep, "--enabled", "--rate", "200", cwd=tmp_path).start()
        procs.append(sim)
        session = zenoh.open(zenoh_config([ep], mode="client"))
        cp = Inbox(session, keys.key("PSM1", keys.MEASURED_CP))
        status = Inbox(session, keys.key("PSM1", keys.SIM_STATUS))
        assert wait_until(lambda: len(cp) > 0, 60.0), sim.log_text()

        def position() -> np.ndarray:
            return np.array(codec.decode_pose_stamped(cp.last()).position)

        servo = session.declare_publisher(
            keys.key("PSM1", keys.SERVO_CP), congestion_control=zenoh.CongestionControl.BLOCK
        )
        a = position()
        b = a + np.array([0.0, 0.03, 0.0])
        n = 200
        for i in range(int(0.4 * n) + 1):  # 40 % of a 3 cm line, about 5 ms apart
            msg = codec.PoseStamped(a + (b - a) * i / n, stamp=time.time(), frame_id="PSM1_base")
            servo.put(codec.encode_pose_stamped(msg))
            time.sleep(0.005)
        os.killpg(router.proc.pid, signal.SIGKILL)  # the link is gone mid-stream
        router.proc.wait(10.0)
        time.sleep(1.0)
        assert sim.proc.poll() is None, f"the simulator died with the router:\n{sim.log_text()}"

        router2 = WaryProcess("router", "--listen", ep, cwd=tmp_path).start()
        procs.append(router2)
        router2.wait_for("listening on")
        n_cp = len(cp)
        assert wait_until(lambda: len(cp) > n_cp + 20, 30.0), "measured_cp did not resume after the router came back"
        n_status = len(status)
        assert wait_until(lambda: len(status) > n_status, 5.0)
        report = json.loads(codec.decode_string(status.last()))
        assert report["mode"] == "hold" and report["state"] == "ENABLED", report
        p1 = position()
        settle(0.3)
        p2 = position()
        assert np.linalg.norm(p2 - p1) < 1e-5, "the arm moved after the link was lost"
        along = float(np.dot(p1 - a, (b - a) / np.linalg.norm(b - a)))  # m along the line
        assert along > 1e-3, "the arm never followed the stream"
        assert along < 0.4 * 0.03 + 1e-3, f"the arm went {along * 1000:.1f} mm, past the last setpoint it got"
        assert np.linalg.norm(p1 - (a + along * (b - a) / np.linalg.norm(b - a))) < 1e-3  # on the line
        servo.undeclare()
    finally:
        if session is not None:
            session.close()
        for p in reversed(procs):
            p.cleanup()
