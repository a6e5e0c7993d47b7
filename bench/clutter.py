"""Benchmark a cluttered scene: ``wary run`` against ``wary sim`` while perception floods it with detections.

Prints one JSON object. Each phase starts new processes: ``wary sim --enabled`` (no scene) and
``wary run --obstacles-key bench/clutter`` with the model learned from the shipped planar
demonstrations (the cached one), on the ``wary demo`` plane. This process homes the arm onto the
start of the cat/chair scene, then publishes a ``vision_msgs/Detection3DArray`` on the obstacles key
at ``rate`` Hz (:class:`tests.support.clutter.ClutterPublisher`: pre-encoded messages, a fresh
stamp each, positions moved by 1 mm of detector noise between messages) and sends goals back and
forth between the scene's start and goal for ``--seconds`` (default 20), as ``bench/loop.py`` does.

The phases (``--phases``, default all):

* ``far``: N = 0, 10, 30, 100, 300, 1000 detections at 10 Hz and at 30 Hz, every one at least 30 cm
  outside the model's workspace box (``tests.support.clutter.far_detections``; labels cat, chair,
  marker and three unknown ones): irrelevant to any motion. N = 0 at each rate is the baseline;
* ``near``: chairs (a learned class: a compiled Gaussian on the centre) beside the nominal path,
  3.5-5 cm from it, within the reach of their class, so that the solver and the safety check do
  work: 16 near (all in the solver at the default ``--max-obstacles 16``), 16 near among 300 far at
  10 Hz, and 48 near among 300 far (16 in the solver, 48 in the check);
* ``tick``: the tick's own compute in this process, without the wire (the controller and an ideal
  arm on a simulated clock, ``tests.support.control_loop.Loop``, with the node's threaded planner
  and perception worker): 16 near chairs among 300 far, and 16 near markers (a ``surface``
  feature, whose terms are linearised at the plan every tick), start to goal; p50/p99/max of
  ``Controller.tick`` over the streaming ticks, in wall time (``compute_*``) and in the loop
  thread's CPU time (``cpu_*``: without the time other processes or the GIL's other holders took).

Per phase: ``rate_hz`` (``servo_cp`` per second of streaming), ``latency_p50_ms``/``latency_p99_ms``
(``measured_cp`` arrival -> ``servo_cp``), ``gap_p99_ms``, ``deadline_misses``, ``compute_p50_ms``/
``compute_p99_ms`` (the tick's own compute), all as the controller measures them
(``controller/status`` ``loop.run``); ``restarts`` (streams restarted after a stall), ``goals``,
``reached`` (goals that ended ``holding``), ``outcomes``, and ``perception`` (the status's counts of
the last message: received, culled, in the solver, in the safety check), the publisher's messages
and late wake-ups, the load average. ``compare`` puts each far phase against the N = 0 phase of its
rate measured in the same run: rate, gap p99 difference (ms), latency p99 ratio.

Opt out with ``WARY_SKIP_CLUTTER_BENCH=1``: it then prints ``{"skipped": ...}``.

    python bench/clutter.py [--seconds 20] [--phases far,near,tick] [--far 0,300] [--rates 10] [--cache-dir DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from wary.controller.client.controller import ControllerClient, wait_until  # noqa: E402
from wary.controller.client.processes import WaryProcess, free_tcp_port, loopback  # noqa: E402
from wary.controller.formats.plane import to_base  # noqa: E402
from wary.controller.formats.scene import load_scene  # noqa: E402
from wary.controller.learning.cache import cached_model  # noqa: E402
from wary.controller.model.files import read_model  # noqa: E402
from wary.controller.service.goals import nominal_duration  # noqa: E402
from wary.controller.tasks.demo import APPROACH_HEIGHT, DEMO_PLANE_ORIGIN, examples_root  # noqa: E402

from tests.support.clutter import ClutterPublisher, far_detections, near_detections  # noqa: E402

KEY = "bench/clutter"
FAR_COUNTS = (0, 10, 30, 100, 300, 1000)
RATES = (10.0, 30.0)
NEAR_PHASES = ((16, 0), (16, 300), (48, 300))  # (near, far), at 10 Hz
NEAR_LABEL = "chair"
TICK_PHASES = (("chair", 16, 300), ("marker", 16, 0))  # (label, near, far)
PERIOD_S = 0.002  # s, the loop's period
TICK_OFFSETS = (0.03, 0.04)  # m from the nominal: near enough that all 16 terms matter to the plan (in the solver)


def scene_ends() -> tuple[np.ndarray, np.ndarray]:
    """The cat/chair scene's start and goal, task coordinates (2,) m."""
    scene = load_scene(examples_root() / "heldout" / "scenes" / "cat_chair.yaml")
    return np.array(scene.start, float), np.array(scene.goal, float)


def nominal(model, start, goal) -> np.ndarray:
    dt = model.settings.dt
    n = round(nominal_duration(model, start, goal, 0.5) / dt)
    return model.skill.rollout(start, goal, n * dt, dt).x


def run_phase(model_dir: Path, far: list, near: list, rate: float, seconds: float, extra: tuple[str, ...] = ()
              ) -> dict:
    """One phase with new processes: ``far`` + ``near`` detections at ``rate`` Hz for ``seconds`` of motions."""
    start, goal = scene_ends()
    origin = np.array(DEMO_PLANE_ORIGIN)
    ends = [to_base(start, origin)[0], to_base(goal, origin)[0]]
    po = [str(v) for v in DEMO_PLANE_ORIGIN]
    sim_port, ctl_port = free_tcp_port(), free_tcp_port()
    sim = WaryProcess("sim", "--enabled", "--plane-origin", *po, "--listen", loopback(sim_port), name="sim")
    ctl = WaryProcess("run", "--model", str(model_dir), "--plane-origin", *po, "--obstacles-key", KEY,
                      "--listen", loopback(ctl_port), "--connect", loopback(sim_port), *extra, name="run")
    client = pub = None
    goals, outcomes, reasons = 0, {}, []
    try:
        sim.start()
        ctl.start()
        client = ControllerClient([loopback(sim_port), loopback(ctl_port)], obstacles_key=KEY)
        if not (wait_until(lambda: client.pose is not None, 60) and wait_until(lambda: client.status is not None, 60)):
            raise RuntimeError("simulator or controller did not start:\n" + sim.log_text() + ctl.log_text())
        if not client.enable_and_home(30):
            raise RuntimeError(f"the arm did not home: {client.state}")
        for target in (ends[0] + np.array([0.0, 0.0, APPROACH_HEIGHT]), ends[0]):
            if not client.move_to(target, 5e-4, 30):
                raise RuntimeError("move_cp to the start did not arrive")
        wait_until(lambda: client.status["arm_problem"] == "", 5)
        pub = ClutterPublisher(client.session, KEY, far, near, rate=rate).start()
        time.sleep(1.0)  # the controller has taken the clutter in before the first goal
        t_end = time.monotonic() + seconds
        while time.monotonic() < t_end:
            client.send_goal(ends[(goals + 1) % 2])
            goals += 1
            client.wait_state(("moving",), 5)
            end = client.wait_state(("holding", "stopped", "fault"), 30)
            state = "timeout" if end is None else end["state"]
            outcomes[state] = outcomes.get(state, 0) + 1
            if end is not None and end["reason"]:
                reasons.append(end["reason"])
            if state != "holding":
                break  # the next goal would start from wherever this one ended
        status = client.fresh_status(3.0) or client.status
    finally:
        if pub is not None:
            pub.close()
        if client is not None:
            client.close()
        for p in (ctl, sim):
            p.stop()
            p.cleanup()
    run = status["loop"]["run"]
    return {
        "far": len(far), "near": len(near), "rate_hz_published": rate,
        "rate_hz": run["rate_hz"],
        "latency_p50_ms": run["latency_p50_ms"],
        "latency_p99_ms": run["latency_p99_ms"],
        "gap_p99_ms": run["gap_p99_ms"],
        "gap_max_ms": run["gap_max_ms"],
        "deadline_misses": run["deadline_misses"],
        "commands": status["loop"]["commands"],
        "compute_p50_ms": run["compute_p50_ms"],
        "compute_p99_ms": run["compute_p99_ms"],
        "restarts": status["counts"]["restarts"],
        "goals": goals,
        "reached": outcomes.get("holding", 0),
        "all_reached": outcomes.get("holding", 0) == goals,
        "outcomes": outcomes,
        "stop_reasons": reasons,
        "perception": status.get("perception"),
        "dropped": status["dropped"],
        "published": pub.sent if pub is not None else 0,
        "publisher_late": pub.late if pub is not None else 0,
        "loadavg_1min": round(os.getloadavg()[0], 2),
    }


def paced(loop, seconds: float, until: tuple[str, ...] = ()) -> None:
    """Step ``loop`` (tests.support.control_loop.Loop) once per period of real time for ``seconds`` s, or until
    the controller's state is one of ``until``."""
    t0 = time.perf_counter()
    for k in range(round(seconds / PERIOD_S)):
        loop.step()
        if loop.ctl.state.value in until:
            return
        wait = t0 + (k + 1) * PERIOD_S - time.perf_counter()
        if wait > 0:
            time.sleep(wait)


def tick_phase(model_dir: Path, label: str, n_near: int, n_far: int, rng: np.random.Generator) -> dict:
    """The controller's tick timed in this process (see the module doc), from the scene's start to its goal."""
    from wary.controller.service.control import Controller
    from wary.controller.service.planner import ThreadPlanner

    from tests.support.control_loop import ORIGIN, Loop

    start, goal = scene_ends()
    loop = Loop(model_dir, start)
    planner = ThreadPlanner(loop.model.skill)
    loop.ctl = Controller(loop.model, loop.catalogue, loop.ctl.settings, planner=planner)
    loop.ctl.warm_up()  # as the node does before its first tick
    lim = loop.model.settings.limits
    path = nominal(loop.model, start, goal)
    loop.set_detections([*far_detections(lim.lower, lim.upper, n_far, rng, plane_origin=ORIGIN),
                         *near_detections(path, n_near, plane_origin=ORIGIN, label=label, offsets=TICK_OFFSETS)])
    times: list[float] = []
    cpu: list[float] = []
    tick = loop.ctl.tick

    solver: list[int] = []

    def timed(inp, now):
        t, c = time.perf_counter(), time.thread_time()
        out = tick(inp, now)
        if out is not None:
            times.append(time.perf_counter() - t)
            cpu.append(time.thread_time() - c)
            solver.append(loop.ctl.tracker.terms.count)
        return out

    loop.ctl.tick = timed
    try:
        # paced in real time (the clock is the loop's own, the planner and perception threads run at
        # their real speed): a simulated clock would outrun them
        paced(loop, 0.05)  # the perception worker's first scene
        loop.send_goal(goal)
        paced(loop, 15.0, ("holding", "stopped", "fault"))
    finally:
        planner.close()
    if not times:
        return {"label": label, "near": n_near, "far": n_far, "ticks": 0, "state": loop.ctl.state.value,
                "reason": loop.ctl.reason}
    t, c = 1000 * np.array(times), 1000 * np.array(cpu)
    summary = loop.ctl.tracker.summary()
    return {"label": label, "near": n_near, "far": n_far, "ticks": int(t.size), "state": loop.ctl.state.value,
            "reason": loop.ctl.reason, "compute_p50_ms": round(float(np.median(t)), 3),
            "compute_p99_ms": round(float(np.percentile(t, 99)), 3), "compute_max_ms": round(float(t.max()), 3),
            "cpu_p50_ms": round(float(np.median(c)), 3), "cpu_p99_ms": round(float(np.percentile(c, 99)), 3),
            "period_ms": 1000 * loop.ctl.settings.period, "in_solver": summary["in_solver"],
            "in_solver_max": int(max(solver)), "ticks_with_16_in_solver": int(sum(k >= 16 for k in solver)),
            "in_check": summary["in_check"], "static_terms": loop.ctl.tracker.static,
            "loadavg_1min": round(os.getloadavg()[0], 2)}


def compare(phase: dict, base: dict) -> dict:
    """A far phase against the N = 0 phase at the same rate."""
    return {
        "rate_hz": phase["rate_hz"], "base_rate_hz": base["rate_hz"],
        "gap_p99_minus_base_ms": round(phase["gap_p99_ms"] - base["gap_p99_ms"], 3),
        "latency_p99_ratio": round(phase["latency_p99_ms"] / base["latency_p99_ms"], 3),
        "all_reached": phase["all_reached"], "restarts": phase["restarts"],
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="how long to keep the controller moving, per phase")
    ap.add_argument("--phases", default="far,near,tick", help="far, near, tick (comma-separated)")
    ap.add_argument("--far", default=",".join(map(str, FAR_COUNTS)), help="far counts of the far phases")
    ap.add_argument("--rates", default=",".join(f"{r:g}" for r in RATES), help="publication rates of the far phases")
    ap.add_argument("--cache-dir", type=Path, help="model cache root (default: the user cache dir)")
    ap.add_argument("--run-arg", action="append", default=[], help="an extra argument for wary run (repeatable)")
    args = ap.parse_args()
    if os.environ.get("WARY_SKIP_CLUTTER_BENCH"):
        print(json.dumps({"skipped": "WARY_SKIP_CLUTTER_BENCH is set"}))
        return 0
    model_dir, _ = cached_model(examples_root() / "demos", args.cache_dir)
    model = read_model(model_dir)
    lim = model.settings.limits
    start, goal = scene_ends()
    path = nominal(model, start, goal)
    rng = np.random.default_rng(7)
    far_all = far_detections(lim.lower, lim.upper, max(FAR_COUNTS), rng, plane_origin=DEMO_PLANE_ORIGIN)
    phases = [p.strip() for p in args.phases.split(",") if p.strip()]
    extra = tuple(args.run_arg)
    out: dict = {"far": [], "near": [], "tick": [], "compare": {}}
    t0 = time.monotonic()
    if "far" in phases:
        counts = [int(v) for v in args.far.split(",")]
        for rate in (float(v) for v in args.rates.split(",")):
            for n in counts:
                out["far"].append(run_phase(model_dir, far_all[:n], [], rate, args.seconds, extra))
                print(json.dumps({"progress": {k: out["far"][-1][k] for k in (
                    "far", "rate_hz_published", "rate_hz", "gap_p99_ms", "all_reached")}}), file=sys.stderr)
        for rate in {p["rate_hz_published"] for p in out["far"]}:
            base = next((p for p in out["far"] if p["rate_hz_published"] == rate and p["far"] == 0), None)
            if base is None:
                continue
            out["compare"][f"{rate:g}Hz"] = {str(p["far"]): compare(p, base) for p in out["far"]
                                             if p["rate_hz_published"] == rate and p["far"] > 0}
    if "near" in phases:
        for n_near, n_far in NEAR_PHASES:
            near = near_detections(path, n_near, plane_origin=DEMO_PLANE_ORIGIN, label=NEAR_LABEL)
            out["near"].append(run_phase(model_dir, far_all[:n_far], near, 10.0, args.seconds, extra))
            print(json.dumps({"progress": {k: out["near"][-1][k] for k in (
                "near", "far", "rate_hz", "compute_p99_ms", "all_reached")}}), file=sys.stderr)
    if "tick" in phases:
        for label, n_near, n_far in TICK_PHASES:
            out["tick"].append(tick_phase(model_dir, label, n_near, n_far, np.random.default_rng(3)))
            print(json.dumps({"progress": out["tick"][-1]}), file=sys.stderr)
    out.update({"seconds_per_phase": args.seconds, "wary_run_args": list(extra), "cpus": os.cpu_count(),
                "wall_s": round(time.monotonic() - t0, 1)})
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
