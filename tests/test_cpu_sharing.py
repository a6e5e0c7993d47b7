"""How the simulator, the controller and an observer share a small machine's CPU: the simulator's
GIL switch interval, the machine's CPU pressure in ``sim/status``, and a watcher's niceness."""

from __future__ import annotations

import os
import sys
import threading

import pytest
import wary.sim.node as sim_node
from wary.controller.client.priority import WATCHER_NICE, lower_priority
from wary.controller.client.starvation import pressure_share
from wary.controller.formats.scene import Scene
from wary.sim.diagnostics import cpu_pressure_us
from wary.sim.node import SWITCH_INTERVAL, SimConfig, SimNode

from tests.support.fake_session import FakeSession

PSI = "some avg10=1.50 avg60=7.36 avg300=11.49 total=6242727711\nfull avg10=0.00 avg60=0.00 avg300=0.00 total=0\n"


def test_the_simulator_hands_the_gil_over_within_its_switch_interval_while_it_runs(monkeypatch):
    seen = []
    monkeypatch.setattr(sim_node, "run_loop", lambda *a, **k: seen.append(sys.getswitchinterval()))
    before = sys.getswitchinterval()
    node = SimNode(SimConfig(scene=Scene(start=(0.0, 0.0), goal=(0.1, 0.0))), session=FakeSession())
    try:
        node.run()
    finally:
        node.close()
    assert seen == [pytest.approx(SWITCH_INTERVAL, rel=1e-3)] and SWITCH_INTERVAL < 1e-3  # the default is 5 ms
    assert sys.getswitchinterval() == before  # given back


def test_cpu_pressure_is_the_some_total_of_the_psi_file_or_none(tmp_path):
    f = tmp_path / "cpu"
    f.write_text(PSI)
    assert cpu_pressure_us(f) == 6242727711
    for text in ("", "some avg10=1.50\n", "some total=many\n"):
        f.write_text(text)
        assert cpu_pressure_us(f) is None, text
    assert cpu_pressure_us(tmp_path / "missing") is None  # a kernel without PSI, or not Linux


def test_the_status_document_carries_the_machines_cpu_pressure():
    node = SimNode(SimConfig(scene=Scene(start=(0.0, 0.0), goal=(0.1, 0.0))), session=FakeSession())
    try:
        doc = node.diagnostics()
    finally:
        node.close()
    now = cpu_pressure_us()
    assert (doc["cpu_pressure_us"] is None) if now is None else (0 < doc["cpu_pressure_us"] <= now)


def test_the_pressure_share_is_the_stall_time_over_the_wall_time_between_two_documents():
    before = {"cpu_pressure_us": 1_000_000, "wall_time": 10.0}
    assert pressure_share(before, {"cpu_pressure_us": 2_500_000, "wall_time": 13.0}) == pytest.approx(0.5)
    assert pressure_share(before, {"cpu_pressure_us": 1_000_000, "wall_time": 12.0}) == 0.0
    # no figure without both documents, both pressures and some time between them
    assert pressure_share(None, before) is None
    assert pressure_share(before, {"cpu_pressure_us": None, "wall_time": 12.0}) is None
    assert pressure_share({"wall_time": 10.0}, {"cpu_pressure_us": 5, "wall_time": 12.0}) is None
    assert pressure_share(before, {"cpu_pressure_us": 2_000_000, "wall_time": 10.0}) is None


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="per-thread niceness is Linux's")
def test_a_watcher_lowers_every_thread_it_has_and_those_they_start_inherit_it():
    ready, release = threading.Event(), threading.Event()
    tids = {}

    def worker(name):
        tids[name] = threading.get_native_id()
        ready.set()
        release.wait(10)

    def spawn(name):
        ready.clear()
        t = threading.Thread(target=worker, args=(name,))
        t.start()
        ready.wait(10)
        return t

    # in a forked child: niceness cannot be raised again, and pytest's own threads must keep theirs
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:
        try:
            first = spawn("before")
            start = os.getpriority(os.PRIO_PROCESS, 0)
            lowered = lower_priority()
            later = spawn("after")
            nice = [os.getpriority(os.PRIO_PROCESS, tids[n]) - start for n in ("before", "after")]
            own = os.getpriority(os.PRIO_PROCESS, 0) - start
            lower_priority(19)
            floor = os.getpriority(os.PRIO_PROCESS, 0)
            os.write(write, repr((lowered, nice, own, floor, lower_priority())).encode())
            release.set()
            first.join()
            later.join()
        finally:
            os._exit(0)
    os.close(write)
    with os.fdopen(read) as f:
        lowered, nice, own, floor, again = eval(f.read())
    os.waitpid(pid, 0)
    assert lowered >= 2  # the calling thread and the one already running
    assert nice == [WATCHER_NICE, WATCHER_NICE] and own == WATCHER_NICE
    assert floor == 19 and again == 0  # 19 is the floor: nothing further to lower
