"""One simulator, one controller and a client as real processes: the rig of the service's integration tests."""

from __future__ import annotations

import numpy as np
import pytest
from wary.controller.client.controller import ControllerClient, wait_until
from wary.controller.client.processes import WaryProcess, free_tcp_port, loopback
from wary.controller.formats.plane import DEFAULT_PLANE_ORIGIN, to_base, to_plane
from wary.controller.model.files import read_model
from wary.controller.service.goals import nominal_duration
from wary.sim.launch import SimProcess

ORIGIN = np.array(DEFAULT_PLANE_ORIGIN)
OBSTACLES_KEY = "test/obstacles"


class Rig:
    """One simulator, one controller and a client."""

    def __init__(self, model_dir):
        self.model_dir = model_dir
        self.sim_port = free_tcp_port()
        self.ctl_port = free_tcp_port()
        self.sim = SimProcess(port=self.sim_port)
        self.ctl = WaryProcess("run", "--model", str(model_dir), "--listen", loopback(self.ctl_port),
                               "--connect", loopback(self.sim_port), "--obstacles-key", OBSTACLES_KEY, name="run")
        self.client: ControllerClient | None = None

    def start(self) -> Rig:
        self.sim.start()
        self.ctl.start()
        self.client = ControllerClient([loopback(self.sim_port), loopback(self.ctl_port)],
                                       obstacles_key=OBSTACLES_KEY)
        assert wait_until(lambda: self.client.pose is not None, 60), self.sim.log_text()
        assert wait_until(lambda: self.client.status is not None, 60), self.ctl.log_text()
        return self

    def logs(self) -> str:
        return f"--- run ---\n{self.ctl.log_text()[-3000:]}\n--- sim ---\n{self.sim.log_text()[-2000:]}"

    def ready_at(self, task_point, home: bool = False) -> None:
        """Enable and home (if needed, or if ``home``), then move_cp onto the plane at ``task_point``."""
        c = self.client
        s = c.state
        if home or s is None or s.state != "ENABLED" or not s.is_homed:
            assert c.enable_and_home(30), self.logs()
        target = to_base(np.asarray(task_point, float), ORIGIN)[0]
        assert c.move_to(target, 5e-4, 30), self.logs()
        assert wait_until(lambda: c.status["arm_problem"] == "", 5), c.status

    def go(self, task_goal, timeout: float = 20.0) -> tuple[dict, np.ndarray]:
        """Send a goal and wait for the controller to finish; returns (final status, path in task coordinates)."""
        c = self.client
        c.start_recording()
        c.send_goal(to_base(np.asarray(task_goal, float), ORIGIN)[0])
        assert c.wait_state(("moving",), 5) is not None, (c.status, self.logs())
        return self.finish(timeout)

    def finish(self, timeout: float = 20.0) -> tuple[dict, np.ndarray]:
        """Wait for the motion under way (recording) to end; (final status, path in task coordinates)."""
        c = self.client
        end = c.wait_state(("holding", "stopped", "fault"), timeout)
        path = c.stop_recording()
        assert end is not None, self.logs()
        raise_if_starved(end)
        return end, to_plane(path, ORIGIN)

    def stop(self) -> None:
        if self.client is not None:
            self.client.close()
        self.ctl.cleanup()
        self.sim.cleanup()


def nominal_path(model_dir, start, goal):
    model = read_model(model_dir)
    dt = model.settings.dt
    n = round(nominal_duration(model, start, goal, 0.5) / dt)
    return model.skill.rollout(start, goal, n * dt, dt)


class LoadStall(AssertionError):
    """The simulator process was starved of CPU for 50 ms and the controller stopped, as it must.

    On a 2-core machine shared with other work this happens now and then; the safety behaviour
    itself is tested by the killed-simulator test. Tests that are about something else rerun.
    """


def raise_if_starved(end: dict) -> None:
    if end["state"] == "stopped" and "stale" in (end.get("reason") or ""):
        raise LoadStall(end["reason"])


RERUN_ON_STALL = pytest.mark.flaky(reruns=2, only_rerun=["LoadStall"])
