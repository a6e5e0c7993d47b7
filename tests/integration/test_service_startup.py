"""Start-up through real processes: a goal sent as soon as ``wary run`` is up is executed, not rejected.

The arm publishes ``operating_state`` at 1 Hz; a controller that waited for it would refuse a goal
sent in its first second ("no operating_state received yet"). It asks the simulator for the state
at start-up (a Zenoh query) and holds a goal that arrives before the arm's first state for up to
``--arm-wait``.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
import yaml
from wary.controller.client.controller import ControllerClient, wait_until
from wary.controller.client.processes import WaryProcess, free_tcp_port, loopback
from wary.controller.formats.plane import DEFAULT_PLANE_ORIGIN, to_base
from wary.sim.launch import SimProcess

pytestmark = pytest.mark.integration

START, GOAL = np.array([0.0, 0.05]), np.array([0.10, 0.06])


def _scene(tmp_path):
    path = tmp_path / "start.yaml"
    path.write_text(yaml.safe_dump({"start": START.tolist(), "goal": GOAL.tolist()}))
    return path


def _controller(model_dir, port, sim_port, *extra):
    return WaryProcess("run", "--model", str(model_dir), "--listen", loopback(port), "--connect", loopback(sim_port),
                       *extra, name="run")


def _first_status_times(client: ControllerClient, timeout: float) -> tuple[float, float]:
    """Monotonic times of the first controller/status and of the first one that shows the arm's state."""
    assert wait_until(lambda: client.status is not None, timeout)
    first = time.monotonic()
    assert wait_until(lambda: client.status.get("arm") is not None, 5.0, period=0.002), client.status
    return first, time.monotonic()


@pytest.mark.slow  # 8 s: make test-all; a goal before the arm exists, held then started, is the test below
def test_a_goal_sent_as_soon_as_the_controller_is_up_is_executed(planar_model_dir, tmp_path):
    sim_port, ctl_port = free_tcp_port(), free_tcp_port()
    sim = SimProcess("--enabled", "--at-start", "--scene", str(_scene(tmp_path)), port=sim_port)
    ctl = _controller(planar_model_dir, ctl_port, sim_port)
    client = None
    try:
        sim.start()
        client = ControllerClient([loopback(sim_port), loopback(ctl_port)])
        assert wait_until(lambda: client.pose is not None and client.state is not None, 60), sim.log_text()
        time.sleep(1.2)  # the simulator's own start-up publications are long gone
        ctl.start()
        first, with_arm = _first_status_times(client, 120)
        # the state came from the start-up query: not up to a second later with the next 1 Hz publication
        assert with_arm - first < 0.15, (with_arm - first, ctl.log_text()[-2000:])
        client.start_recording()
        client.send_goal(to_base(GOAL, DEFAULT_PLANE_ORIGIN)[0])
        end = client.wait_state(("holding", "stopped", "fault"), 30)
        statuses = list(client.statuses)
        client.stop_recording()
        assert end is not None and end["state"] == "holding", (end, ctl.log_text()[-3000:])
        assert end["counts"]["rejected"] == 0 and any(s["state"] == "moving" for s in statuses)
        assert np.linalg.norm(client.position() - to_base(GOAL, DEFAULT_PLANE_ORIGIN)[0]) < 0.002
    finally:
        if client is not None:
            client.close()
        ctl.cleanup()
        sim.cleanup()


def test_a_goal_sent_before_the_arm_exists_is_held_and_started_when_it_appears(planar_model_dir, tmp_path):
    sim_port, ctl_port = free_tcp_port(), free_tcp_port()
    ctl = _controller(planar_model_dir, ctl_port, sim_port, "--arm-wait", "60")
    sim = SimProcess("--enabled", "--at-start", "--scene", str(_scene(tmp_path)), port=sim_port)
    client = None
    try:
        ctl.start()
        client = ControllerClient([loopback(ctl_port)])
        assert wait_until(lambda: client.status is not None, 120), ctl.log_text()
        client.send_goal(to_base(GOAL, DEFAULT_PLANE_ORIGIN)[0])
        assert wait_until(lambda: (client.status["inputs"]["goal"].get("waiting") or {}).get("waiting_for"), 5), \
            client.status["inputs"]["goal"]
        waiting = client.status["inputs"]["goal"]["waiting"]
        assert waiting["waiting_for"] == ["PSM1/measured_cp", "PSM1/operating_state"] and waiting["arm_wait_s"] == 60
        assert client.status["state"] == "idle" and client.status["counts"]["rejected"] == 0
        sim.start()  # the arm appears; the controller connects to it by itself
        end = client.wait_state(("holding", "stopped", "fault"), 90)
        assert end is not None and end["state"] == "holding", (end, ctl.log_text()[-3000:], sim.log_text()[-1000:])
        assert end["counts"]["rejected"] == 0 and end["inputs"]["goal"]["waiting"] is None
    finally:
        if client is not None:
            client.close()
        ctl.cleanup()
        sim.cleanup()


def test_without_the_arm_the_held_goal_is_rejected_after_the_wait(planar_model_dir, tmp_path):
    ctl_port = free_tcp_port()
    ctl = _controller(planar_model_dir, ctl_port, free_tcp_port(), "--arm-wait", "0.5")
    client = None
    try:
        ctl.start()
        client = ControllerClient([loopback(ctl_port)])
        assert wait_until(lambda: client.status is not None, 120), ctl.log_text()
        client.send_goal(to_base(GOAL, DEFAULT_PLANE_ORIGIN)[0])
        t0 = time.monotonic()
        end = client.wait_state(("stopped",), 10)
        assert end is not None and end["reason"] == "goal rejected: no measured_cp received yet", end
        assert time.monotonic() - t0 >= 0.4
    finally:
        if client is not None:
            client.close()
        ctl.cleanup()
