"""Each fault of issue 7 ends in its documented state and recovers: real processes over Zenoh.

Most tests share one rig: ``wary sim``, ``wary run --namespace relay`` (so that it hears nothing
from the simulator directly) and, between them, :class:`~tests.support.fault_proxy.FaultProxy` in a
process of its own (:class:`~tests.support.fault_proxy.FaultProxyProcess`) that carries every key the
controller uses and spoils them on demand (duplicates, swaps, late copies, clock offsets); a
:class:`ControllerClient` plays the operator. The controller runs on a copy of the learned planar model,
so the model directory can be replaced and deleted.
The router test has its own processes: ``wary router`` and, as Zenoh *clients* of it (one path for
every message), ``wary sim`` and ``wary run``.

The documented states are those of :mod:`wary.controller.service.inbox` and
:mod:`wary.controller.service.freshness` (and the README's "Reliability and security").
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import re
import shutil
import signal
import time

import numpy as np
import pytest
from wary.controller.client.controller import ControllerClient, wait_until
from wary.controller.client.processes import WaryProcess, free_tcp_port, loopback
from wary.controller.formats.plane import to_base, to_plane
from wary.controller.model.files import read_model, write_model
from wary.controller.service.goals import nominal_duration
from wary.controller.wire import codec
from wary.sim.launch import SimProcess

from tests.support.fault_proxy import GOAL, MEASURED_CP, OBSTACLES, OPERATING_STATE, FaultProxyProcess
from tests.support.service_rig import (
    NEVER_RERUN,
    ORIGIN,
    RERUN_ON_STALL,
    LoadStall,
    Rig,
    nominal_path,
)

pytestmark = pytest.mark.integration

NS = "relay"
OBST = "test/obstacles"
FRAME = "PSM1_base"


def base(task_point) -> np.ndarray:
    return to_base(np.asarray(task_point, float), ORIGIN)[0]


def digest(model_dir) -> str:
    return hashlib.sha256((model_dir / "skill.yaml").read_bytes()).hexdigest()[:12]


def settle(seconds: float = 0.3) -> None:
    """Let messages in flight arrive (never part of an assertion's condition)."""
    time.sleep(seconds)


class ProxyRig(Rig):
    """Simulator, controller in namespace ``relay``, the fault proxy between them, a client."""

    def __init__(self, model_dir, *run_args: str):
        self.model_dir = model_dir
        self.sim_port, self.ctl_port, self.proxy_port = free_tcp_port(), free_tcp_port(), free_tcp_port()
        self.sim = SimProcess(port=self.sim_port)
        self.ctl = WaryProcess("run", "--model", str(model_dir), "--listen", loopback(self.ctl_port),
                               "--namespace", NS, "--obstacles-key", OBST, *run_args, name="run")
        self.proxy: FaultProxyProcess | None = None
        self.client: ControllerClient | None = None

    def start(self) -> ProxyRig:
        self.sim.start()
        self.ctl.start()
        self.proxy = FaultProxyProcess([loopback(self.sim_port), loopback(self.ctl_port)],
                                       loopback(self.proxy_port), NS, OBST)
        self.client = ControllerClient([loopback(self.sim_port), loopback(self.proxy_port)], obstacles_key=OBST)
        assert wait_until(lambda: self.client.pose is not None, 60), self.sim.log_text()
        assert wait_until(lambda: self.client.status is not None, 60), self.ctl.log_text()
        return self

    def stop(self) -> None:
        if self.client is not None:
            self.client.close()
        if self.proxy is not None:
            self.proxy.close()
        self.ctl.cleanup()
        self.sim.cleanup()

    def mark(self) -> None:
        super().mark()
        if self.proxy is not None:
            self.proxy.mark_gaps()

    def raise_if_starved(self, end: dict) -> None:
        """:meth:`Rig.raise_if_starved`; a failure also says the relay's largest arrival gaps."""
        try:
            super().raise_if_starved(end)
        except LoadStall:
            raise
        except AssertionError as exc:
            raise AssertionError(f"{exc}; largest arrival gaps at the relay: {self.proxy.gap_summary()}") from None

    def inputs(self, topic: str) -> dict:
        """The controller's freshness figures for one input, from a status published after now."""
        return self.client.fresh_status()["inputs"][topic]


@pytest.fixture(scope="module")
def rig(planar_model_dir, tmp_path_factory):
    model_dir = tmp_path_factory.mktemp("faults") / "model"
    shutil.copytree(planar_model_dir, model_dir)
    r = ProxyRig(model_dir)
    r.source_model_dir = planar_model_dir
    try:
        yield r.start()
    finally:
        r.stop()


def delta(after: dict, before: dict, *names: str) -> dict:
    return {n: after[n] - before[n] for n in names}


# ------------------------------------------------------------------------- duplicates and order


@NEVER_RERUN
def test_duplicated_late_and_out_of_order_measured_cp_are_dropped_and_counted(rig):
    c = rig.client
    c.publish_obstacles([])
    rig.ready_at([0.02, 0.02])
    before = rig.inputs(MEASURED_CP)
    injected = dict(rig.proxy.injected[MEASURED_CP])
    rig.proxy.set(MEASURED_CP, duplicate_every=5, swap_every=7, late_copy_every=11, late_copy_delay=0.1)
    try:
        goal = np.array([0.10, 0.06])
        end, path = rig.go(goal)
    finally:
        rig.proxy.set(MEASURED_CP)
    settle()
    after = rig.inputs(MEASURED_CP)
    done = {k: rig.proxy.injected[MEASURED_CP][k] - injected.get(k, 0) for k in ("duplicated", "swapped", "late_copy")}
    assert min(done.values()) > 20, done  # the motion took long enough for each fault to happen
    assert end["state"] == "holding", (end, rig.logs())
    assert np.linalg.norm(path[-1] - goal) < 0.002
    got = delta(after, before, "duplicate", "out_of_order", "suspect", "clock_jumps", "invalid")
    assert got == {"duplicate": done["duplicated"] + done["late_copy"], "out_of_order": done["swapped"],
                   "suspect": 0, "clock_jumps": 0, "invalid": 0}, (got, done)
    assert after["dropped"]["duplicate stamp"] - before["dropped"].get("duplicate stamp", 0) == got["duplicate"]
    assert rig.ctl.alive() and "dropped duplicate stamp relay/PSM1/measured_cp" in rig.ctl.log_text()


@NEVER_RERUN
def test_a_delayed_measured_cp_stream_is_reported_bounded_and_recovers(rig):
    # 80 ms on every pose: later than the 50 ms staleness budget, yet arrivals stay 2 ms apart, so
    # only the stamps' lag tells; documented: accepted, reported as late, and during a motion
    # bounded by the tracking-error stop; a timely stream again reaches a new goal
    c = rig.client
    c.publish_obstacles([])
    start, goal = np.array([0.02, 0.02]), np.array([0.10, 0.06])
    rig.ready_at(start)
    before = rig.inputs(MEASURED_CP)
    rig.proxy.set(MEASURED_CP, delay=0.08)
    try:
        settle(0.5)
        slow = rig.inputs(MEASURED_CP)
        end, path = rig.go(goal)
    finally:
        rig.proxy.set(MEASURED_CP)
    assert slow["lag_excess_ms"] > 60, slow  # reported while the stream is slow
    assert end["state"] == "holding" or (end["state"] == "stopped" and end["reason"].startswith("tracking error")), \
        (end, rig.logs())
    if end["state"] == "holding":
        assert np.linalg.norm(path[-1] - goal) < 0.002
    # a tracking-error stop brakes first (docs/safety.md): count once the brake has ended
    assert wait_until(lambda: not c.status.get("braking"), 1.0), c.status.get("brake")
    n_servo = c.n_servo
    settle(0.3)
    assert c.n_servo == n_servo, "servo_cp after the motion ended"
    after = rig.inputs(MEASURED_CP)
    assert after["late"] - before["late"] > 100, (before, after)  # every delayed pose of the motion
    assert after["suspect"] == before["suspect"] and after["clock_jumps"] == before["clock_jumps"], after
    end, path = rig.go(start)  # timely again: reached
    assert end["state"] == "holding", (end, rig.logs())
    assert np.linalg.norm(path[-1] - start) < 0.002
    assert rig.ctl.alive()


# slow (make test-all) for now: in two fresh-clone runs of .ci/run on 2026-12-24 it failed (the lag measured
# 92 ms against 83 +- 6; then a motion after the accepted fit stopped on the tracking error) while it passed
# in the working tree: a cold-start sensitivity not yet understood, to be found, not hidden by a rerun
@pytest.mark.slow
@NEVER_RERUN
def test_with_adapt_lag_a_slow_link_is_measured_and_goals_are_reached(planar_model_dir):
    # the same 80 ms on every pose, to a controller run with --adapt-lag: the lag it measures during
    # the first motion (the sim's ~3 ms plus the link's 80) is used from then on, so motions reach
    r = ProxyRig(planar_model_dir, "--adapt-lag")
    try:
        r.start()
        c = r.client
        c.publish_obstacles([])
        start, goal = np.array([0.02, 0.02]), np.array([0.10, 0.06])
        r.ready_at(start)
        r.proxy.set(MEASURED_CP, delay=0.08)
        settle(0.5)
        # a motion may stop on the tracking error before its first fit is accepted (the first 0.2 s
        # of measurements are needed); from the first accepted fit on, every motion must reach
        ends, measured_at = [], None
        for k in range(6):
            target = goal if k % 2 == 0 else start
            if measured_at is None and c.fresh_status()["servo_lag"]["accepted"] > 0:
                measured_at = k
            if measured_at is not None and k >= measured_at + 2:
                break
            r.ready_at(to_plane(c.position()[None], ORIGIN)[0])  # a stopped motion leaves the arm anywhere
            end, path = r.go(target)
            ends.append((end["state"], end["reason"], float(np.linalg.norm(path[-1] - target))))
        lag = c.fresh_status()["servo_lag"]
    finally:
        r.stop()
    assert lag["adapt"] is True and measured_at is not None and measured_at <= 2, (lag, ends)
    assert lag["in_use_ms"] == pytest.approx(83.0, abs=6.0), lag
    after = ends[measured_at:]
    assert len(after) == 2 and all(e[0] == "holding" and e[2] < 0.002 for e in after), ends


@NEVER_RERUN
def test_duplicated_and_older_goals_and_obstacles_are_ignored(rig):
    c = rig.client
    start, goal = np.array([0.02, 0.02]), np.array([0.12, 0.08])
    t_obst = time.time()
    empty = codec.encode_detections(codec.DetectionArray((), t_obst, FRAME))
    c.put_raw(OBST, empty)
    rig.ready_at(start)
    assert wait_until(lambda: c.status["obstacles"] == [], 3), c.status
    here = to_plane(c.position()[None], ORIGIN)[0]
    cat = nominal_path(rig.model_dir, here, goal).x[40]  # on the path, early
    before = c.fresh_status()
    t_goal = time.time()
    the_goal = codec.encode_pose_stamped(codec.PoseStamped(base(goal), stamp=t_goal, frame_id=FRAME))
    c.start_recording()
    rig.mark()
    c.put_raw("controller/goal", the_goal)
    assert c.wait_state(("moving",), 5) is not None, rig.logs()
    moving = c.status
    # a copy of the goal, a goal stamped before it, a copy of the obstacle list and an older list
    # with a cat on the path: all dropped; the motion goes on to the goal as if nothing came
    c.put_raw("controller/goal", the_goal)
    elsewhere = base([0.02, 0.10])
    c.put_raw("controller/goal", codec.encode_pose_stamped(codec.PoseStamped(elsewhere, stamp=t_goal - 0.5,
                                                                             frame_id=FRAME)))
    c.put_raw(OBST, empty)
    old_cat = codec.Detection("cat", base(cat), np.full(3, 0.01), id="old_cat")
    c.put_raw(OBST, codec.encode_detections(codec.DetectionArray((old_cat,), t_obst - 0.3, FRAME)))
    end, path = rig.finish()
    assert end["state"] == "holding", (end, rig.logs())
    assert np.linalg.norm(path[-1] - goal) < 0.002
    assert end["counts"]["goals"] == moving["counts"]["goals"] == before["counts"]["goals"] + 1
    assert end["obstacles"] == [] and np.min(np.linalg.norm(path - cat, axis=1)) < 0.005  # it never saw the cat
    g = delta(end["inputs"][GOAL], before["inputs"][GOAL], "accept", "duplicate", "out_of_order")
    o = delta(end["inputs"][OBSTACLES], before["inputs"][OBSTACLES], "duplicate", "out_of_order")
    assert g == {"accept": 1, "duplicate": 1, "out_of_order": 1} and o == {"duplicate": 1, "out_of_order": 1}
    held = end["inputs"][GOAL]["held"]
    assert held["reason"].startswith("out of order") and np.allclose(held["position"], elsewhere, atol=1e-6)


# ------------------------------------------------------------------------------------ clock jumps


JUMP = re.compile(r"^clock jump: relay/PSM1/(measured_cp|operating_state) stamps jumped by ([+-][0-9.]+) s")
DOUBT = "relay/PSM1/operating_state in doubt: "  # the stop when an operating_state beats measured_cp to it


@pytest.mark.slow  # 7 s: make test-all; the same through the service's step is tests/test_service_fault_states.py
@NEVER_RERUN
def test_an_arm_clock_jump_stops_the_motion_and_a_new_goal_then_reaches(rig):
    c = rig.client
    c.publish_obstacles([])
    start, goal = np.array([0.02, 0.02]), np.array([0.12, 0.08])
    offset = 0.0
    try:
        for jump in (+3600.0, -3600.0):
            rig.ready_at(start)
            before = c.fresh_status()
            rig.mark()
            c.send_goal(base(goal))
            assert c.wait_state(("moving",), 5) is not None, rig.logs()
            settle(0.3)
            offset += jump
            rig.proxy.set(MEASURED_CP, offset=offset)
            rig.proxy.set(OPERATING_STATE, offset=offset)
            end = c.wait_state(("stopped", "holding", "fault"), 5)
            assert end is not None, rig.logs()
            rig.raise_if_starved(end)
            m = JUMP.match(end["reason"])
            assert end["state"] == "stopped" and (m or end["reason"].startswith(DOUBT)), end["reason"]
            assert m is None or float(m[2]) == pytest.approx(jump, abs=0.1)
            n_servo = c.n_servo
            # operating_state (1 Hz) is in doubt until two samples on the new clock: no goal meanwhile
            jumps0 = before["inputs"][OPERATING_STATE]["clock_jumps"]
            assert wait_until(lambda j=jumps0: c.status["inputs"][OPERATING_STATE]["clock_jumps"] > j, 5), \
                c.status["inputs"]
            assert c.n_servo == n_servo, "servo_cp after the stop"
            now = c.fresh_status()
            assert now["state"] == "stopped" and now["last_clock_jump"]["offset_s"] == pytest.approx(jump, abs=0.1)
            assert now["inputs"][MEASURED_CP]["clock_jumps"] == before["inputs"][MEASURED_CP]["clock_jumps"] + 1
            assert now["counts"]["clock_jumps"] >= before["counts"]["clock_jumps"] + 2  # measured_cp, operating_state
            assert now["arm_problem"] == "" and now["inputs"][OPERATING_STATE]["in_doubt"] == ""
            end, path = rig.go(start)  # recovers: a new goal on the new clock is reached
            assert end["state"] == "holding", (end, rig.logs())
            assert np.linalg.norm(path[-1] - start) < 0.002
    finally:
        rig.proxy.set(MEASURED_CP, offset=offset)  # keep the arm's clock where it is: no jump later
        rig.proxy.set(OPERATING_STATE, offset=offset)
    assert "the sender's clock jumped by" in rig.ctl.log_text()


@NEVER_RERUN
def test_a_goal_from_a_jumped_clock_is_held_until_a_second_one_confirms_it(rig):
    c = rig.client
    c.publish_obstacles([])
    start, goal = np.array([0.02, 0.02]), np.array([0.08, 0.05])
    rig.ready_at(start)
    for offset, target in ((-3600.0, goal), (0.0, start)):  # the operator's clock jumps back, then forward
        rig.proxy.set(GOAL, offset=offset)
        before = c.fresh_status()
        c.send_goal(base(target))
        assert wait_until(lambda: (c.status["inputs"][GOAL]["held"] or {}).get("reason") == "suspected clock jump",
                          3), c.status["inputs"][GOAL]
        settle(0.2)
        held = c.fresh_status()
        assert held["state"] == before["state"] and held["counts"]["goals"] == before["counts"]["goals"]
        assert "clock jump" in held["inputs"][GOAL]["in_doubt"]
        end, path = rig.go(target)  # the same goal again, on the same (new) clock: confirmed
        assert end["state"] == "holding", (end, rig.logs())
        assert np.linalg.norm(path[-1] - target) < 0.002
        assert end["inputs"][GOAL]["clock_jumps"] == before["inputs"][GOAL]["clock_jumps"] + 1
        assert end["inputs"][GOAL]["held"] is None and end["inputs"][GOAL]["in_doubt"] == ""


# ------------------------------------------------------------------------------ model directory


@pytest.mark.slow  # 8 s: make test-all; the same through the service's step is tests/test_service_fault_states.py
@RERUN_ON_STALL
def test_a_model_replaced_while_moving_is_used_from_the_next_goal(rig):
    c = rig.client
    c.publish_obstacles([])
    start, goal = np.array([0.0, 0.0]), np.array([0.15, 0.10])
    rig.ready_at(start)
    if c.fresh_status()["model_loaded"]["digest"] != digest(rig.model_dir):
        # a rerun after the first attempt wrote the slower model but never installed it: the original back
        shutil.rmtree(rig.model_dir)
        shutil.copytree(rig.source_model_dir, rig.model_dir)
        assert wait_until(lambda: c.status["model_watch"]["on_disk"] == "loaded" and not c.status["model_pending"],
                          5), c.status["model_watch"]
    old = read_model(rig.model_dir)
    old_digest = c.fresh_status()["model_loaded"]["digest"]
    assert old_digest == digest(rig.model_dir)
    slower = dataclasses.replace(old, duration=1.5 * old.duration)
    c.start_recording()
    rig.mark()
    c.send_goal(base(goal))
    assert c.wait_state(("moving",), 5) is not None, rig.logs()
    write_model(rig.model_dir, slower)  # what wary learn does: the whole directory swapped in one step
    new_digest = digest(rig.model_dir)
    assert new_digest != old_digest
    assert wait_until(lambda: c.status["model_pending"] or c.status["state"] != "moving", 5), c.status
    mid = c.status
    end = c.wait_state(("holding", "stopped", "fault"), 20)
    c.stop_recording()
    assert end is not None, rig.logs()
    rig.raise_if_starved(end)
    assert mid["state"] == "moving" and mid["model_pending"], "the new model was not staged during the motion"
    assert end["state"] == "holding" and end["model_loaded"]["digest"] == old_digest  # finished on the old model
    assert end["model_watch"]["on_disk"] == "loaded" and end["model_watch"]["latest"] == new_digest
    here = to_plane(c.position()[None], ORIGIN)[0]
    end, _ = rig.go(start)
    assert end["state"] == "holding", (end, rig.logs())
    assert end["model_loaded"]["digest"] == new_digest and not end["model_pending"]
    assert end["counts"]["model_reloads"] >= 1
    assert end["duration_s"] == pytest.approx(nominal_duration(slower, here, start, 0.5), abs=0.03)
    assert end["duration_s"] > 1.3 * nominal_duration(old, here, start, 0.5)


@RERUN_ON_STALL
def test_a_deleted_model_directory_is_reported_and_the_service_keeps_running(rig):
    # a rerun gets the module's rig as the first attempt left it, the directory deleted: put the
    # model back first (and again at the end, for whatever runs later on this rig)
    c = rig.client
    c.publish_obstacles([])
    if not rig.model_dir.exists():
        shutil.copytree(rig.source_model_dir, rig.model_dir)
        assert wait_until(lambda: c.status["model_watch"]["on_disk"] == "loaded", 5), c.status["model_watch"]
    loaded = c.fresh_status()["model_loaded"]["digest"]
    try:
        shutil.rmtree(rig.model_dir)
        assert wait_until(lambda: c.status["model_watch"]["on_disk"] == "missing", 5), c.status["model_watch"]
        start, goal = np.array([0.02, 0.02]), np.array([0.08, 0.06])
        rig.ready_at(start)
        end, path = rig.go(goal)
        assert end["state"] == "holding", (end, rig.logs())
        assert np.linalg.norm(path[-1] - goal) < 0.002
        assert end["model_loaded"]["digest"] == loaded and end["model_watch"]["on_disk"] == "missing"
        assert rig.ctl.alive() and "is gone: running on the loaded model" in rig.ctl.log_text()
    finally:
        if not rig.model_dir.exists():
            shutil.copytree(rig.source_model_dir, rig.model_dir)


# ----------------------------------------------------------------------------------------- router


class RouterRig(Rig):
    """``wary router``; ``wary sim`` and ``wary run`` as Zenoh clients of it; a client of it."""

    def __init__(self, model_dir, tmp_path):
        self.model_dir = model_dir
        self.port = free_tcp_port()
        self.ep = loopback(self.port)
        cfg = tmp_path / "client.json5"
        cfg.write_text('{ mode: "client", scouting: { multicast: { enabled: false }, gossip: { enabled: false } } }\n')
        self.router = WaryProcess("router", "--listen", self.ep, name="router")
        self.sim = WaryProcess("sim", "--config", str(cfg), "--connect", self.ep, name="sim")
        self.ctl = WaryProcess("run", "--model", str(model_dir), "--config", str(cfg), "--connect", self.ep,
                               "--obstacles-key", OBST, name="run")
        self.client: ControllerClient | None = None

    def start(self) -> RouterRig:
        self.router.start()
        assert wait_until(lambda: "listening on" in self.router.log_text(), 30), self.router.log_text()
        self.sim.start()
        self.ctl.start()
        self.client = ControllerClient([self.ep], obstacles_key=OBST)
        assert wait_until(lambda: self.client.pose is not None, 60), self.sim.log_text()
        assert wait_until(lambda: self.client.status is not None, 60), self.ctl.log_text()
        return self

    def stop(self) -> None:
        if self.client is not None:
            self.client.close()
        self.ctl.cleanup()
        self.sim.cleanup()
        self.router.cleanup()


STALE = re.compile(r"^arm state stale: no measured_cp for (\d+) ms$")


@pytest.mark.slow  # 13 s: make test-all; a router killed mid-motion is tests/integration/test_fault_injection.py's
@NEVER_RERUN
def test_router_killed_and_restarted_mid_motion_stops_reports_and_recovers(planar_model_dir, tmp_path):
    r = RouterRig(planar_model_dir, tmp_path)
    try:
        r.start()
        c = r.client
        c.publish_obstacles([])
        start, goal = np.array([0.0, 0.0]), np.array([0.15, 0.10])
        r.ready_at(start)
        pid = r.ctl.proc.pid
        before = c.fresh_status()
        c.send_goal(base(goal))
        assert c.wait_state(("moving",), 5) is not None, r.logs()
        settle(0.5)
        n_servo = c.n_servo
        assert wait_until(lambda: c.n_servo > n_servo + 50, 2), "the controller is not streaming"
        os.killpg(r.router.proc.pid, signal.SIGKILL)  # every link is gone at once
        r.router.proc.wait(5)
        time.sleep(1.5)
        r.router = WaryProcess("router", "--listen", r.ep, name="router").start()
        seq = c.status["seq"]
        assert wait_until(lambda: c.status["seq"] > seq + 2 and c.status["measured_cp_age_ms"] is not None
                          and c.status["measured_cp_age_ms"] < 20, 30), (c.status, r.logs())
        back = c.fresh_status()
        # the controller noticed the silence on its own, in time, and kept its process and session
        assert back["state"] == "stopped", back
        m = STALE.match(back["reason"])
        assert m and int(m[1]) < 1000, back["reason"]  # ~50 ms (the watchdog), far below the outage
        assert back["counts"]["stops"] == before["counts"]["stops"] + 1
        assert r.ctl.alive() and r.ctl.proc.pid == pid
        n_servo = c.n_servo
        settle(0.5)
        assert c.n_servo == n_servo, "servo_cp without a new goal after the router came back"
        sim_status = c.fresh_sim_status()
        assert sim_status is not None and sim_status["mode"] == "hold", sim_status
        r.ready_at(start)  # a new goal after the router is back is reached
        end, path = r.go(goal)
        assert end["state"] == "holding", (end, r.logs())
        assert np.linalg.norm(path[-1] - goal) < 0.002
    finally:
        r.stop()
