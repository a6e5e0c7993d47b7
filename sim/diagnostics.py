"""The simulator's diagnostics: its timing statistics and the JSON document on ``<arm>/sim/status``.

``<arm>/sim/status`` is a std_msgs/String holding one JSON object, published at 1 Hz::

    {"arm": "PSM1", "state": "ENABLED", "is_homed": true, "is_busy": false, "mode": "servo",
     "fault": "", "received": {"servo_cp": 812, ...}, "dropped": {"servo_cp": 0, ...},
     "ignored": {"servo_cp": 0, ...}, "clamped": 0, "sim_time": 12.3, "wall_time": 12.3,
     "physics_steps": 12345,
     "overruns": 0, "step_us_p50": 21.0, "step_us_p99": 48.2, "publish_us_p50": 80.1,
     "publish_us_p99": 150.3, "publish_hz": 499.8, "publish_gaps": 0, "publish_gap_ms_max": 2.3,
     "servo_cp_late": 0, "servo_cp_delay_ms_max": 0.4, "cpu_pressure_us": 61234567,
     "contacts": {"cat_0": 0, ...}}

``received``, ``dropped`` and ``ignored`` count per input topic (:mod:`wary.sim.inbox`; the
registered simulator rigs add theirs, whatever the scene, :mod:`wary.sim.rigs`). ``contacts``
counts, per obstacle (keyed by its detection id on ``scene/obstacles``), the physics steps in which
the arm touched it. ``publish_gaps`` counts, since the start, the times two consecutive joint
publishes were more than ``PUBLISH_GAP`` apart (the process was not scheduled, or its loop fell
behind: the simulator's own evidence that it was starved, which the tests read before blaming a
stale-state stop on the machine's load); ``publish_gap_ms_max`` is the largest gap in the last second.
``servo_cp_late`` counts, since the start, the ``servo_cp`` commands delivered more than
``LATE_COMMAND`` later than the best of their stream (:class:`wary.sim.inbox.DeliveryDelays`: a sending or a
receiving thread not scheduled, the other half of that evidence); ``servo_cp_delay_ms_max`` is the
largest such delay in the last second. ``cpu_pressure_us`` is the machine's, not the simulator's:
Linux's CPU pressure stall information (``some total=`` of ``/proc/pressure/cpu``), the time in us
since boot during which at least one runnable task waited for a CPU, or null where the kernel does
not offer it. Between two documents it tells whether the computer had a CPU free for whoever asked,
the simulator's receiving threads, the controller's and Zenoh's among them, which the simulator's
own counters cannot see.
"""

from __future__ import annotations

import collections
import time
from pathlib import Path

import numpy as np
from wary.sim.arm import ArmBehaviour
from wary.sim.inbox import Inbox

CPU_PRESSURE = Path("/proc/pressure/cpu")
PUBLISH_GAP = 0.025  # s: half the controller's 50 ms staleness budget, twelve joint periods at 500 Hz


class Timings:
    """The last physics-step and publish durations (ns) and publish times (monotonic s)."""

    def __init__(self) -> None:
        self.step_ns: collections.deque[int] = collections.deque(maxlen=20000)
        self.pub_ns: collections.deque[int] = collections.deque(maxlen=10000)
        self.pub_times: collections.deque[float] = collections.deque(maxlen=4000)
        self.gaps = 0  # publishes more than PUBLISH_GAP after the one before, since the start

    def published(self, duration_ns: int) -> None:
        """Record one publish of the joint messages that took ``duration_ns``, ending now."""
        now = time.monotonic()
        if self.pub_times and now - self.pub_times[-1] > PUBLISH_GAP:
            self.gaps += 1
        self.pub_times.append(now)
        self.pub_ns.append(duration_ns)

    def max_gap_ms(self, now: float) -> float:
        """The largest gap between consecutive joint publishes over the last second, ms (0 with fewer than two)."""
        recent = [t for t in self.pub_times if now - t <= 1.0]
        return 1000.0 * float(np.diff(recent).max()) if len(recent) > 1 else 0.0

    def publish_hz(self, now: float) -> float:
        """The joint messages' rate over the last second (Hz; 0 with fewer than three)."""
        recent = [t for t in self.pub_times if now - t <= 1.0]
        if len(recent) > 2 and recent[-1] > recent[0]:
            return (len(recent) - 1) / (recent[-1] - recent[0])
        return 0.0

    def percentiles_us(self) -> dict[str, float]:
        """Median and 99th percentile of the step and publish durations, µs (0 before any)."""
        steps = np.array(self.step_ns, dtype=float) / 1000.0
        pubs = np.array(self.pub_ns, dtype=float) / 1000.0

        def pct(a: np.ndarray, q: float) -> float:
            return float(np.percentile(a, q)) if len(a) else 0.0

        return {"step_us_p50": pct(steps, 50), "step_us_p99": pct(steps, 99),
                "publish_us_p50": pct(pubs, 50), "publish_us_p99": pct(pubs, 99)}


def cpu_pressure_us(path: Path = CPU_PRESSURE) -> int | None:
    """The machine's cumulative CPU pressure, us: the ``some total=`` of Linux's PSI file ``path``
    (time since boot during which a runnable task waited for a CPU); None where there is none."""
    try:
        first = path.read_text().splitlines()[0]
        return int(first.rsplit("total=", 1)[1])
    except (OSError, IndexError, ValueError):
        return None


def status_document(arm_name: str, arm: ArmBehaviour, inbox: Inbox, timings: Timings, *, sim_time: float,
                    wall_time: float, physics_steps: int, overruns: int, contacts: dict[str, int]) -> dict:
    """The JSON object of ``<arm>/sim/status`` (see the module docstring); times s."""
    s = arm.status()
    return {
        "arm": arm_name,
        "state": s.state,
        "is_homed": s.is_homed,
        "is_busy": s.is_busy,
        "mode": arm.mode,
        "fault": arm.fault_reason,
        "received": inbox.received.snapshot(),
        "dropped": inbox.dropped.snapshot(),
        "ignored": inbox.ignored.snapshot(),
        "clamped": arm.clamped,
        "sim_time": sim_time,
        "wall_time": wall_time,
        "physics_steps": physics_steps,
        "overruns": overruns,
        **timings.percentiles_us(),
        "publish_hz": round(timings.publish_hz(time.monotonic()), 2),
        "publish_gaps": timings.gaps,
        "publish_gap_ms_max": round(timings.max_gap_ms(time.monotonic()), 2),
        "servo_cp_late": inbox.delays.late,
        "servo_cp_delay_ms_max": round(inbox.delays.max_ms(time.time()), 2),
        "cpu_pressure_us": cpu_pressure_us(),
        "contacts": contacts,
    }
