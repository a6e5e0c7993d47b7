"""A watcher's threads yield the CPU to the processes it watches.

``wary demo`` starts the simulator and the controller, then only watches them: it records
``measured_cp`` and waits for states. ``wary view`` draws what they publish. On a 2-core machine the
processes together can ask for more CPU than there is, and whatever a watcher takes is missing from
the 500 Hz exchange between the other two (a ``servo_cp`` that reaches the simulated arm late is a
tracking error). So a watcher lowers its own threads by :data:`WATCHER_NICE` levels: when the CPU
is contended they run after the arm and the controller, and when it is free they run as before.

Linux keeps a niceness per thread, and a thread starts with its creator's: every thread of the
process is lowered (the ones modules started at import, Zenoh's), and those they start later
inherit it. Processes started afterwards would inherit it too: ``wary demo`` lowers itself only
once its children run. An unprivileged process cannot raise its priority again; nothing here needs to.
"""

from __future__ import annotations

import os

WATCHER_NICE = 10  # CFS gives a nice-10 thread about a tenth of a nice-0 one's share under contention


def lower_priority(by: int = WATCHER_NICE, tasks: str = "/proc/self/task") -> int:
    """Lower every thread of this process (listed in ``tasks``) by ``by`` nice levels, to 19 at most;
    returns how many threads it lowered (where there is no ``tasks``: the calling thread only)."""
    try:
        tids = [int(t) for t in os.listdir(tasks)]
    except (OSError, ValueError):
        tids = [0]
    lowered = 0
    for tid in tids:
        try:
            nice = os.getpriority(os.PRIO_PROCESS, tid)
            if nice < 19 and by > 0:
                os.setpriority(os.PRIO_PROCESS, tid, min(19, nice + by))
                lowered += 1
        except OSError:  # the thread ended meanwhile
            continue
    return lowered
