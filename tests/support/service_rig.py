"""One simulator, one controller and a client as real processes: the rig of the service's integration tests."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from wary.controller.client.controller import ControllerClient, wait_until
from wary.controller.client.processes import WaryProcess, free_tcp_port, loopback
from wary.controller.client.starvation import counters, starvation_evidence
from wary.controller.formats.plane import DEFAULT_PLANE_ORIGIN, to_base, to_plane
from wary.controller.model.files import read_model
from wary.controller.service.goals import nominal_duration
from wary.sim.launch import SimProcess

ORIGIN = np.array(DEFAULT_PLANE_ORIGIN)
OBSTACLES_KEY = "test/obstacles"


class Rig:
    """One simulator, one controller and a client."""

    sim_before: dict | None = None  # the simulator's status at the last motion's start (:meth:`mark`)

    def __init__(self, model_dir):
        self.model_dir = model_dir
        self.sim_port = free_tcp_port()
        self.ctl_port = free_tcp_port()
        self.sim = SimProcess(port=self.sim_port)
        self.ctl = WaryProcess("run", "--model", str(model_dir), "--listen", loopback(self.ctl_port),
                               "--connect", loopback(self.sim_port), "--obstacles-key", OBSTACLES_KEY, name="run")
        self.client: ControllerClient | None = None

    def mark(self) -> None:
        """Keep the simulator's latest status as the start of a motion's window (:func:`raise_if_starved`).

        Right after the start none may have come yet (1 Hz): then the next one, within 2.5 s.
        """
        self.sim_before = self.client.sim_status or self.client.fresh_sim_status(2.5)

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
        self.mark()
        c.send_goal(to_base(np.asarray(task_goal, float), ORIGIN)[0])
        assert c.wait_state(("moving",), 5) is not None, (c.status, self.logs())
        return self.finish(timeout)

    def finish(self, timeout: float = 20.0) -> tuple[dict, np.ndarray]:
        """Wait for the motion under way (recording) to end; (final status, path in task coordinates).

        A caller that sent the goal itself calls :meth:`mark` before it, for the stop's window.
        """
        c = self.client
        end = c.wait_state(("holding", "stopped", "fault"), timeout)
        path = c.stop_recording()
        assert end is not None, self.logs()
        self.raise_if_starved(end)
        return end, to_plane(path, ORIGIN)

    def raise_if_starved(self, end: dict) -> None:
        """:func:`raise_if_starved` for a motion of this rig (since :meth:`mark`)."""
        raise_if_starved(end, self.client, self.sim_before)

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
    """A stop on a stale arm state for which the simulator itself reports that it was starved.

    On a 2-core machine shared with other work the simulator is now and then not scheduled for 50 ms
    and the controller stops, as it must; the safety behaviour itself is tested by the
    killed-simulator and freshness tests, which are never rerun. Only :data:`RERUN_ON_STALL` tests
    rerun on it, and only with the simulator's evidence
    (:func:`wary.controller.client.starvation.starvation_evidence`).
    """


class StallEvidence(UserWarning):
    """The evidence behind a :class:`LoadStall`, shown in pytest's warnings summary."""


def stale_stop(end: dict) -> bool:
    """The motion ended stopped on a stale arm state."""
    return end["state"] == "stopped" and "stale" in (end.get("reason") or "")


def raise_if_starved(end: dict, client, before: dict | None) -> None:
    """After a motion's end ``end``: a stale-state stop raises :class:`LoadStall` if the simulator
    reports it was starved since ``before`` (its sim/status at the motion's start), else fails.

    The evidence (or its absence) is in the message, and a LoadStall is also a
    :class:`StallEvidence` warning, so that every rerun shows in the test output with its evidence.
    First of all, the service must have compiled nothing while it ran: a numba kernel its warm-up
    missed is compiled inside a motion on a fresh install (a second or more), never a load stall.
    """
    compiles = end.get("compiles", {})
    assert compiles.get("count") == 0, f"the service compiled numba kernels while running: {compiles}"
    if not stale_stop(end):
        return
    after = client.fresh_sim_status(2.5)
    evidence = starvation_evidence(before, after)
    if evidence is None:
        raise AssertionError(f"stopped on a stale arm state ({end['reason']}) without the simulator's evidence "
                             f"of starvation: sim/status before {counters(before)}, after {counters(after)}")
    load_stall(f"{end['reason']}; the simulator was starved: {evidence}")


def load_stall(message: str) -> None:
    """Raise :class:`LoadStall` with ``message`` (the stop and the simulator's evidence), shown also as a
    :class:`StallEvidence` warning."""
    # pytest's capture takes the attempt's output with it when it is rerun; its warnings summary
    # keeps every attempt's warnings, so the evidence of each rerun is in the test output
    warnings.warn(StallEvidence(f"LoadStall (rerun if the test is marked RERUN_ON_STALL): {message}"), stacklevel=3)
    raise LoadStall(message)


# Only for tests whose subject is not staleness, freshness, clock jumps or delays; a test marked
# with it sets up its own state (a rerun gets no fresh module fixture).
RERUN_ON_STALL = pytest.mark.flaky(reruns=2, only_rerun=["LoadStall"])

# For tests whose subject is staleness, freshness, clock jumps or delays: a stop there is the
# subject, so it is never rerun, whatever the simulator says (tests/test_rerun_rule.py checks that
# every such test carries it and none of them RERUN_ON_STALL).
def NEVER_RERUN(test):
    """Mark ``test`` as one whose subject a stale stop may be (an attribute, not a pytest marker)."""
    test.never_rerun = True
    return test
