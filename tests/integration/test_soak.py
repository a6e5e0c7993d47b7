"""Soak: ``wary sim`` and ``wary run`` for ``WARY_SOAK`` seconds with goals and obstacles changing
every few seconds; prints one JSON object. Skipped unless ``WARY_SOAK=<seconds>`` is set.

    WARY_SOAK=600 .venv/bin/python -m pytest -q -s tests/test_soak.py

What it does (random but seeded, ``WARY_SOAK_SEED``, default 7):

* goals: a random point of the planar demo's workspace (task coordinates 0..0.15 x 0..0.12 m on
  the simulator's default plane), at least 5 cm from the tool and 6 cm from every obstacle;
  the next goal follows once the controller is holding or stopped, or after 2-5 s while it is
  still moving (a goal change mid-motion);
* obstacles: every 1.5-4 s one appears (a cat, a chair, a marker, or an unknown label: ``dog``,
  ``box``), moves by up to 2 cm, or disappears; at most 3, never within 4.5 cm of the tool; the
  list is published at 10 Hz like a perception node, each obstacle with a stable id;
* the controller process's resident memory (``psutil`` if installed, else ``/proc/<pid>/status``
  ``VmRSS``) every second, fitted by least squares after the first minute (MB/min); the loop
  figures of the recent window every 10 s (for a trend).

The JSON: duration, goals sent/reached/superseded (replaced mid-motion)/paused at the next one
(a protective stop still waiting for the path to clear when the next goal came), stops by reason
(numbers stripped), faults, deadline misses, messages dropped per key and reason, memory slope,
and rate/latency/gap figures. ``WARY_SOAK_OUT=<file>`` also writes it to a file. The test fails
only if the controller dies, reports a fault, or never reaches a goal: figures are for reading.
"""

from __future__ import annotations

import json
import os
import random
import re
import threading
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from wary.controller.client.controller import ControllerClient, motion_ended, wait_until
from wary.controller.client.processes import WaryProcess, free_tcp_port, loopback
from wary.controller.formats.plane import DEFAULT_PLANE_ORIGIN, to_base, to_plane
from wary.controller.wire import codec

SOAK = float(os.environ.get("WARY_SOAK", "0") or 0)
SEED = int(os.environ.get("WARY_SOAK_SEED", "7"))
ORIGIN = np.array(DEFAULT_PLANE_ORIGIN)
OBST = "test/obstacles"
LOW, HIGH = np.array([0.0, 0.0]), np.array([0.15, 0.12])  # m, task coordinates
CLASSES = ("cat", "chair", "marker", "dog", "box")  # the last two are unknown labels
CLEAR = 0.045  # m: new obstacles keep this far from the tool and from each other
GOAL_CLEAR = 0.06  # m: goals keep this far from every obstacle (a cat's learned clearance is 4-5 cm)
WARM_UP = 60.0  # s of memory samples left out of the slope

pytestmark = [
    pytest.mark.integration,
    pytest.mark.skipif(SOAK <= 0, reason="opt-in: set WARY_SOAK=<seconds>"),
    pytest.mark.timeout(int(SOAK) + 600),
]


def rss_mb(pid: int) -> float | None:
    """Resident memory of ``pid``, MB (None if it is gone)."""
    try:
        import psutil

        return psutil.Process(pid).memory_info().rss / 2**20
    except ImportError:
        pass
    except Exception:
        return None
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None


def slope_per_min(samples: list[tuple[float, float]]) -> float | None:
    """Least-squares slope of (t s, value) pairs, per minute."""
    if len(samples) < 10:
        return None
    t, v = np.array(samples).T
    return float(np.polyfit(t / 60.0, v, 1)[0])


def reason_kind(reason: str) -> str:
    """A stop reason without its numbers and names, to count by kind."""
    r = re.sub(r"'[^']*'", "'*'", reason)
    r = re.sub(r"\([^)]*\)", "(...)", r)
    return re.sub(r"[-+]?\d+(\.\d+)?", "N", r)


class Scene:
    """The obstacles the soak publishes (task coordinates) and their changes."""

    def __init__(self, rng: random.Random):
        self.rng = rng
        self.obstacles: dict[str, tuple[str, np.ndarray]] = {}
        self.events = Counter()
        self._n = 0

    def _free(self, p: np.ndarray, tool: np.ndarray, skip: str | None = None, clear: float = CLEAR) -> bool:
        return np.linalg.norm(p - tool) >= CLEAR and all(
            np.linalg.norm(p - q) >= clear for k, (_, q) in self.obstacles.items() if k != skip)

    def change(self, tool: np.ndarray) -> None:
        rng = self.rng
        kind = rng.choice(["appear", "move", "disappear"]) if self.obstacles else "appear"
        if kind == "appear" and len(self.obstacles) >= 3:
            kind = "disappear"
        if kind == "appear":
            for _ in range(20):
                p = np.array([rng.uniform(LOW[0], HIGH[0]), rng.uniform(LOW[1], HIGH[1])])
                if self._free(p, tool):
                    self._n += 1
                    label = rng.choice(CLASSES)
                    self.obstacles[f"{label}_{self._n}"] = (label, p)
                    self.events["appear"] += 1
                    return
        elif kind == "move":
            key = rng.choice(sorted(self.obstacles))
            label, p = self.obstacles[key]
            q = np.clip(p + np.array([rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02)]), LOW, HIGH)
            if self._free(q, tool, skip=key):
                self.obstacles[key] = (label, q)
                self.events["move"] += 1
        elif kind == "disappear":
            del self.obstacles[rng.choice(sorted(self.obstacles))]
            self.events["disappear"] += 1

    def detections(self) -> list[codec.Detection]:
        return [codec.Detection(label, to_base(p, ORIGIN)[0], np.full(3, 0.01), id=key)
                for key, (label, p) in sorted(self.obstacles.items())]

    def goal(self, tool: np.ndarray) -> np.ndarray:
        for _ in range(100):
            g = np.array([self.rng.uniform(LOW[0], HIGH[0]), self.rng.uniform(LOW[1], HIGH[1])])
            if np.linalg.norm(g - tool) >= 0.05 and self._free(g, tool, clear=GOAL_CLEAR):
                return g
        return np.clip(tool + 0.05, LOW, HIGH)


def test_soak(planar_model_dir, capsys):
    rng = random.Random(SEED)
    scene = Scene(rng)
    sim_port, ctl_port = free_tcp_port(), free_tcp_port()
    sim = WaryProcess("sim", "--listen", loopback(sim_port), "--enabled", name="sim")
    ctl = WaryProcess("run", "--model", str(planar_model_dir), "--listen", loopback(ctl_port),
                      "--connect", loopback(sim_port), "--obstacles-key", OBST, name="run")
    client = None
    memory: list[tuple[float, float]] = []
    windows: list[dict] = []
    stop = threading.Event()
    lock = threading.Lock()
    sent = reached = superseded = paused = 0
    stops, ends = Counter(), Counter()
    try:
        sim.start()
        ctl.start()
        client = ControllerClient([loopback(sim_port), loopback(ctl_port)], obstacles_key=OBST)
        assert wait_until(lambda: client.pose is not None, 60), sim.log_text()
        assert wait_until(lambda: client.status is not None, 60), ctl.log_text()
        assert client.enable_and_home(30), client.state
        assert client.move_to(to_base(np.array([0.05, 0.05]), ORIGIN)[0], 5e-4, 30)
        assert wait_until(lambda: client.status["arm_problem"] == "", 5), client.status
        pid = ctl.proc.pid
        t0 = time.monotonic()

        def perception() -> None:  # 10 Hz, like a perception node
            while not stop.wait(0.1):
                with lock:
                    dets = scene.detections()
                client.publish_obstacles(dets)

        def sampler() -> None:
            next_window = t0 + 10.0
            while not stop.wait(1.0):
                m = rss_mb(pid)
                now = time.monotonic()
                if m is not None:
                    memory.append((now - t0, m))
                if now >= next_window and client.status is not None:
                    next_window += 10.0
                    rec = client.status["loop"]["recent"]
                    windows.append({"t_s": round(now - t0, 1), **{k: rec[k] for k in (
                        "rate_hz", "latency_p99_ms", "gap_p99_ms", "compute_p99_ms", "deadline_misses")}})

        threads = [threading.Thread(target=perception, daemon=True), threading.Thread(target=sampler, daemon=True)]
        for t in threads:
            t.start()
        next_change = time.monotonic() + rng.uniform(1.5, 4.0)
        t_end = t0 + SOAK
        while time.monotonic() < t_end:
            tool = to_plane(client.position()[None], ORIGIN)[0]
            with lock:
                goal = scene.goal(tool)
            g3 = to_base(goal, ORIGIN)[0]
            seq = client.status["seq"]
            client.send_goal(g3)
            sent += 1
            deadline = time.monotonic() + rng.uniform(2.0, 5.0)
            outcome = None
            while time.monotonic() < min(deadline, t_end):
                if time.monotonic() >= next_change:
                    with lock:
                        scene.change(to_plane(client.position()[None], ORIGIN)[0])
                    next_change = time.monotonic() + rng.uniform(1.5, 4.0)
                s = client.status
                if s["seq"] > seq and s["goal"] is not None and np.allclose(s["goal"], g3, atol=1e-6) \
                        and not s["planning"] and motion_ended(s):
                    outcome = s
                    break
                time.sleep(0.02)
            if outcome is None:
                s = client.status
                if s["state"] == "stopped" and s["reason"].startswith("protective stop"):
                    paused += 1  # still waiting for the path to clear when the next goal came
                else:
                    superseded += 1
                continue
            ends[outcome["state"]] += 1
            if outcome["state"] == "holding":
                reached += 1
            else:
                stops[reason_kind(outcome["reason"])] += 1
            assert outcome["state"] != "fault", (outcome, ctl.log_text()[-3000:])
            assert client.state is not None and client.state.state == "ENABLED", client.state
        stop.set()
        for t in threads:
            t.join(3)
        duration = time.monotonic() - t0
        time.sleep(0.3)
        status = client.fresh_status() or client.status
        sim_status = client.fresh_sim_status() or {}
        alive = ctl.alive()
    finally:
        stop.set()
        if client is not None:
            client.close()
        ctl.cleanup()
        sim.cleanup()
    run = status["loop"]["run"]
    late = [m for m in memory if m[0] >= WARM_UP]
    half = [m for m in memory if m[0] >= duration / 2]
    out = {
        "duration_s": round(duration, 1),
        "seed": SEED,
        "goals_sent": sent,
        "goals_reached": reached,
        "goals_superseded": superseded,
        "goals_paused_at_next": paused,
        "ends": dict(ends),
        "stops_by_reason": dict(stops),
        "faults": status["counts"]["faults"],
        "deadline_misses": run["deadline_misses"],
        "messages_dropped": status["dropped"],
        "dropped_by_reason": {k: v["dropped"] for k, v in status["inputs"].items()},
        "late_samples": {k: v["late"] for k, v in status["inputs"].items()},
        "obstacle_events": dict(scene.events),
        "memory": {
            "rss_start_mb": round(memory[0][1], 1) if memory else None,
            "rss_after_warm_up_mb": round(late[0][1], 1) if late else None,
            "rss_end_mb": round(memory[-1][1], 1) if memory else None,
            "slope_mb_per_min": None if slope_per_min(late) is None else round(slope_per_min(late), 4),
            "slope_second_half_mb_per_min": None if slope_per_min(half) is None else round(slope_per_min(half), 4),
            "samples": len(memory),
        },
        "loop": {k: run[k] for k in ("rate_hz", "latency_p50_ms", "latency_p99_ms", "latency_max_ms", "gap_p50_ms",
                                     "gap_p99_ms", "gap_max_ms", "compute_p50_ms", "compute_p99_ms", "samples")},
        "commands": status["loop"]["commands"],
        "counts": status["counts"],
        "recent_first_last": [windows[0], windows[-1]] if windows else [],
        "recent_latency_p99_ms": [w["latency_p99_ms"] for w in windows],
        "recent_gap_p99_ms": [w["gap_p99_ms"] for w in windows],
        "recent_latency_p99_ms_slope_per_min": slope_per_min(
            [(w["t_s"], w["latency_p99_ms"]) for w in windows if w["latency_p99_ms"] is not None]),
        "sim_overruns": sim_status.get("overruns"),
        "cpus": os.cpu_count(),
        "loadavg_1min": round(os.getloadavg()[0], 2),
    }
    text = json.dumps(out)
    with capsys.disabled():
        print("\n" + text)
    if os.environ.get("WARY_SOAK_OUT"):
        Path(os.environ["WARY_SOAK_OUT"]).write_text(text + "\n")
    assert alive, "the controller died"
    assert reached > 0 and status["counts"]["faults"] == 0, out
