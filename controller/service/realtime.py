"""Opt-in real-time scheduling for the service process (``wary run --realtime``).

On a controller host the loop should not wait behind other programs for a CPU: SCHED_FIFO puts
the control loop's thread ahead of ordinary ones. Only that thread: Zenoh's runtime threads may
spin before they park, and at real-time priority that starved the simulator on this 2-core
machine (its ``measured_cp`` went stale for 50 ms several times a minute). Threads inherit their
creator's policy, so the switch also sets ``SCHED_RESET_ON_FORK``: every thread started from the
loop's thread afterwards (the model watcher, any thread Zenoh's runtime spawns on demand) starts
at the normal policy (``tests/integration/test_realtime.py`` lists each thread's policy). The loop sleeps
between ticks, so it uses a fraction of a core; Linux's real-time throttling
(``sched_rt_runtime_us``) bounds it anyway. Needs root or ``CAP_SYS_NICE`` (or an ``rtprio`` limit
in ``/etc/security/limits.conf``); without it the service runs at normal priority and says so.
"""

from __future__ import annotations

import logging
import os

log = logging.getLogger("wary.service")

DEFAULT_PRIORITY = 20


def make_realtime(priority: int = DEFAULT_PRIORITY) -> str:
    """Switch the calling thread (the control loop's) to SCHED_FIFO at ``priority``; returns "" or why it failed.

    With ``SCHED_RESET_ON_FORK``: threads it starts from then on get the normal policy, not its own.
    """
    if not hasattr(os, "sched_setscheduler"):
        return "SCHED_FIFO is not available on this platform"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO | os.SCHED_RESET_ON_FORK, os.sched_param(priority))
    except (PermissionError, OSError) as exc:
        return f"{type(exc).__name__}: {exc}"
    log.info("real-time scheduling: SCHED_FIFO priority %d for the control loop", priority)
    return ""
