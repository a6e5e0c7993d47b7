"""What the simulator's own ``<arm>/sim/status`` says about its having been starved of CPU.

``wary sim`` counts, since its start, the resynchronisations of its physics loop (``overruns``: more
than 50 physics steps, 50 ms, behind), the gaps of more than 25 ms between two of its
``measured_cp`` publishes (``publish_gaps``) and the ``servo_cp`` commands that reached it more than
10 ms later than the best of their stream (``servo_cp_late``: the controller's sending thread or the
simulator's receiving one was not scheduled). Any one moving between the status before a motion
and the first one after its end (each published at 1 Hz: the window is the motion widened by up to
1 s each side) means the simulated arm was not scheduled for a while, and a stop on a stale state
or a tracking error in that window says more about the computer's load than about the controller.
``wary demo`` reports it with such a stop; the integration tests rerun a test only on it.
"""

from __future__ import annotations

STARVED_OVERRUNS = 1  # resynchronisations of the physics loop, one is enough
STARVED_GAPS = 1  # measured_cp publish gaps over 25 ms (wary.sim.diagnostics.PUBLISH_GAP), one is enough
STARVED_LATE = 1  # servo_cp delivered over 10 ms late (wary.sim.inbox.LATE_COMMAND), one is enough


def pressure_share(before: dict | None, after: dict | None) -> float | None:
    """The share of the time between two ``sim/status`` documents during which some runnable task
    of the machine waited for a CPU (their ``cpu_pressure_us``, Linux PSI), or None without it."""
    if not before or not after or before.get("cpu_pressure_us") is None or after.get("cpu_pressure_us") is None:
        return None
    span = after["wall_time"] - before["wall_time"]
    if span <= 0.0:
        return None
    return (after["cpu_pressure_us"] - before["cpu_pressure_us"]) / (1e6 * span)


def starvation_evidence(before: dict | None, after: dict | None) -> str | None:
    """A sentence naming the counters that moved between two ``sim/status`` documents, or None when
    neither did (or a document is missing: no evidence is no evidence)."""
    if not before or not after:
        return None
    overruns = after["overruns"] - before["overruns"]
    gaps = after["publish_gaps"] - before["publish_gaps"]
    late = after.get("servo_cp_late", 0) - before.get("servo_cp_late", 0)  # a simulator older than the figure: 0
    if overruns < STARVED_OVERRUNS and gaps < STARVED_GAPS and late < STARVED_LATE:
        return None
    return (f"sim/status overruns +{overruns}, measured_cp publish gaps over 25 ms +{gaps} "
            f"(largest in the last second {after['publish_gap_ms_max']:.1f} ms), servo_cp delivered over "
            f"10 ms late +{late} (latest in the last second {after.get('servo_cp_delay_ms_max', 0.0):.1f} ms) "
            f"between wall_time {before['wall_time']:.1f} and {after['wall_time']:.1f} s")


def counters(doc: dict | None) -> str:
    """The starvation counters of one ``sim/status`` document, for a message ("none" without one)."""
    if not doc:
        return "none"
    return (f"overruns {doc['overruns']}, publish_gaps {doc['publish_gaps']}, "
            f"servo_cp_late {doc.get('servo_cp_late', 0)}, wall_time {doc['wall_time']:.1f} s")
