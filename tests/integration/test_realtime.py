"""``wary run --realtime``: only the control loop's thread runs under SCHED_FIFO.

A real ``wary sim`` and ``wary run --realtime`` on loopback; once the controller streams its status
(its loop runs, the model watcher started after the switch, Zenoh's threads up and carrying the
arm's messages), each thread of the ``wary run`` process is read from ``/proc/<pid>/task``.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from wary.controller.client.controller import ControllerClient, wait_until
from wary.controller.client.processes import WaryProcess, free_tcp_port, loopback
from wary.sim.launch import SimProcess

pytestmark = pytest.mark.integration


def thread_policies(pid: int) -> dict[int, tuple[str, int]]:
    """Each thread of ``pid``: tid -> (its name, its scheduling policy without SCHED_RESET_ON_FORK)."""
    out = {}
    for task in Path(f"/proc/{pid}/task").iterdir():
        tid = int(task.name)
        try:
            name = (task / "comm").read_text().strip()
            out[tid] = (name, os.sched_getscheduler(tid) & ~os.SCHED_RESET_ON_FORK)
        except (FileNotFoundError, ProcessLookupError):
            continue  # a thread that ended meanwhile
    return out


def test_only_the_loop_thread_runs_under_sched_fifo(planar_model_dir):
    if not hasattr(os, "sched_setscheduler"):
        pytest.skip("no sched_setscheduler on this platform")
    sim_port, ctl_port = free_tcp_port(), free_tcp_port()
    sim = SimProcess(port=sim_port)
    ctl = WaryProcess("run", "--model", str(planar_model_dir), "--listen", loopback(ctl_port),
                      "--connect", loopback(sim_port), "--realtime", name="run")
    client = None
    try:
        sim.start()
        ctl.start()
        client = ControllerClient([loopback(sim_port), loopback(ctl_port)])
        assert wait_until(lambda: client.status is not None and client.status["measured_cp_age_ms"] is not None,
                          60), ctl.log_text()
        log = ctl.log_text()
        if "staying at normal priority" in log:
            pytest.skip("this process may not set SCHED_FIFO: " + log.split("staying at normal priority", 1)[1][:200])
        assert "SCHED_FIFO priority 20 for the control loop" in log, log
        threads = thread_policies(ctl.proc.pid)
    finally:
        if client is not None:
            client.close()
        ctl.cleanup()
        sim.cleanup()
    # zenoh-shm's watchdog threads ("Watchdog Validator", "Watchdog Confirmator"; /proc shows 15 characters)
    # are started lazily by Zenoh itself with a real-time priority of their own, with or without
    # --realtime, wherever the process may: they are Zenoh's, not threads wary started or switched
    zenoh_own = {tid for tid, (name, _) in threads.items() if name.startswith("Watchdog ")}
    fifo = {tid: name for tid, (name, policy) in threads.items() if policy == os.SCHED_FIFO and tid not in zenoh_own}
    # the loop runs on the main thread (tid = pid); the model watcher started after the switch, and
    # Zenoh's runtime threads, are all at the normal policy
    assert fifo == {ctl.proc.pid: threads[ctl.proc.pid][0]}, threads
    assert len(threads) > 3, threads  # Python's threads (the watcher, the planner) and Zenoh's
    assert all(policy == os.SCHED_OTHER for tid, (_, policy) in threads.items()
               if tid != ctl.proc.pid and tid not in zenoh_own), threads
