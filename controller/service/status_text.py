"""One line of text for a ``controller/status`` document (``wary status``, ``wary goal``)."""

from __future__ import annotations


def _mm(value) -> str:
    return "-" if value is None else f"{1000 * float(value):.1f} mm"


def status_line(doc: dict) -> str:
    """A human summary of one status: state and reason, goal distance, obstacles, lag, loop.

    Parameters
    ----------
    doc: a ``controller/status`` JSON object (as :meth:`Controller.status` and the node build it);
        keys that are missing are shown as ``-``.
    """
    parts = [str(doc.get("state", "?"))]
    if doc.get("reason"):
        parts[0] += f" ({doc['reason']})"
    if doc.get("goal") is not None:
        parts.append(f"to goal {_mm(doc.get('distance_to_goal_m'))}")
    obstacles = doc.get("obstacles") or []
    if obstacles:
        parts.append("obstacles " + ", ".join(
            f"{o.get('label')}={o.get('class')} {_mm(o.get('clearance_m'))}" for o in obstacles))
    lag = doc.get("servo_lag") or {}
    if lag:
        est = lag.get("estimate_ms")
        parts.append(f"servo lag {lag.get('in_use_ms')} ms in use"
                     + ("" if est is None else f", {est} ms measured") + (" (adapting)" if lag.get("adapt") else ""))
    run = (doc.get("loop") or {}).get("run") or {}
    if run.get("rate_hz") is not None:
        parts.append(f"loop {run['rate_hz']} Hz, latency p99 {run.get('latency_p99_ms')} ms, "
                     f"misses {run.get('deadline_misses')}")
    dropped = doc.get("dropped") or {}
    if any(dropped.values()):
        parts.append("dropped " + ", ".join(f"{k} {v}" for k, v in dropped.items() if v))
    return "; ".join(parts)
