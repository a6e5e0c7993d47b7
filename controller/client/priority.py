"""An observer's threads yield the CPU to the processes it watches.

``wary demo`` starts the simulator and the controller, then only watches them: it records
``measured_cp`` and waits for states. On a 2-core machine the three processes together can ask for
more CPU than there is, and whatever the observer takes is missing from the 500 Hz exchange between
the other two (a ``servo_cp`` that reaches the simulated arm late is a tracking error). So, once its
children run, the observer lowers its own threads to :data:`OBSERVER_NICE`: when the CPU is
contended they run after the arm and the controller, and when it is free they run as before.

Linux keeps a niceness per thread, and a thread starts with its creator's: every thread of the
process is lowered (Zenoh's included), and those they start later inherit it. Processes started
afterwards would inherit it too, hence "after starting the children". An unprivileged process
cannot raise its priority again; nothing here needs to.
"""

from __future__ import annotations

import os

OBSERVER_NICE = 10  # CFS gives a nice-10 thread about a tenth of a nice-0 one's share under contention


def yield_to_children(nice: int = OBSERVER_NICE, tasks: str = "/proc/self/task") -> int:
    """Lower every thread of this process (listed in ``tasks``) to niceness ``nice`` where it is
    higher; returns how many were lowered (0 where the system has no per-thread niceness)."""
    try:
        tids = [int(t) for t in os.listdir(tasks)]
    except (OSError, ValueError):
        return 0
    lowered = 0
    for tid in tids:
        try:
            if os.getpriority(os.PRIO_PROCESS, tid) < nice:
                os.setpriority(os.PRIO_PROCESS, tid, nice)
                lowered += 1
        except OSError:  # the thread ended meanwhile
            continue
    return lowered
