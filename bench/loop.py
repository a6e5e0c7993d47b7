"""Benchmark the controller service's loop: ``wary run`` driving ``wary sim``, each in its own process.

Prints one JSON object. The simulator serves the cat/chair scene (``examples/planar``) on the
``wary demo`` plane; the controller runs the model learned from the shipped demonstrations (the
cached one, learning it if needed); this process sends goals back and forth between the scene's
start and goal for ``--seconds`` (default 60), so that the controller streams almost all the time.

Figures (rate, latency p99 and gap p99 have budgets: ``BUDGET`` below, README.md "Benchmarks"):

* ``rate_hz``: ``servo_cp`` per second while streaming (the controller's own count);
* ``latency_p50_ms``, ``latency_p99_ms``: ``measured_cp`` arrival -> ``servo_cp`` put, measured
  inside the controller (receiver's monotonic clock) for every tick driven by a new sample;
* ``gap_p99_ms``: between consecutive ``servo_cp`` of a stream, measured inside the controller;
* ``deadline_misses``: commands more than 1.5 periods after the previous one, or whose sample's
  latency exceeded a period;
* also the same gaps as received here (``received_gap_p99_ms``, after Zenoh), compute time, the
  number of motions, clamps, stream restarts, and ``ratios`` (figure / budget; <= 1 is within).

**``--compare``** runs three phases, each with new processes and ``--seconds`` of motions, and
prints each phase's figures under ``phases`` with ``ratios`` between them (``--rounds N`` repeats
the three in turn, to spread the machine's other load over them):

* ``no_plan``: ``wary run --plan-rate 0``, the loop without ``controller/plan`` (the baseline);
* ``plan``: ``wary run`` as shipped, publishing its plan at 20 Hz and each nominal;
* ``view``: the same with ``wary view --model ... --mcap ...`` running and a Foxglove WebSocket
  client (``tests/support/foxglove_client.py``) subscribed to every channel it serves.

``phases`` holds the median over the rounds, ``spread`` (with ``--rounds`` > 1) the largest over
the smallest value of each figure over the rounds of a phase: how much two runs of the same thing
differ on this machine, the noise the ratios between phases are to be read against.

**``--load``** runs the loop twice with a CPU burner (a process spinning on the last core, the
second of this machine's two, ``sched_setaffinity``) for the whole run: at normal priority and with
``wary run --realtime`` (new processes each time), and prints each under ``phases`` with the
ratios realtime / normal: what real-time priority buys the loop when another program wants a core.

Opt out (CI, a loaded machine) with ``WARY_SKIP_LOOP_BENCH=1``: it then prints ``{"skipped": ...}``.

    python bench/loop.py [--seconds 60] [--cache-dir DIR] [--compare [--rounds N] | --load]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from wary.controller.client.controller import ControllerClient, wait_until
from wary.controller.client.processes import WaryProcess, free_tcp_port, loopback
from wary.controller.formats.plane import to_base
from wary.controller.formats.scene import load_scene
from wary.controller.learning.cache import cached_model
from wary.controller.tasks.demo import APPROACH_HEIGHT, DEMO_PLANE_ORIGIN, examples_root

BUDGET = {"rate_hz": 500.0, "latency_p99_ms": 2.0, "gap_p99_ms": 3.0}
PHASES = ("no_plan", "plan", "view")
COMPARED = ("rate_hz", "latency_p50_ms", "latency_p99_ms", "gap_p99_ms", "compute_p50_ms", "compute_p99_ms",
            "misses_per_1000")
ROOT = Path(__file__).resolve().parents[1]


def run_phase(model_dir: Path, seconds: float, *, realtime: bool = False, plan: bool = True, view: bool = False
              ) -> dict:
    """One run of ``seconds`` of motions with new processes; the figures of the module docstring."""
    scene_file = examples_root() / "heldout" / "scenes" / "cat_chair.yaml"
    scene = load_scene(scene_file)
    origin = np.array(DEMO_PLANE_ORIGIN)
    ends = [to_base(np.array(scene.start), origin)[0], to_base(np.array(scene.goal), origin)[0]]
    po = [str(v) for v in DEMO_PLANE_ORIGIN]
    sim_port, ctl_port, view_port = free_tcp_port(), free_tcp_port(), free_tcp_port()
    sim = WaryProcess("sim", "--scene", str(scene_file), "--plane-origin", *po, "--listen", loopback(sim_port),
                      name="sim")
    ctl = WaryProcess("run", "--model", str(model_dir), "--plane-origin", *po, "--listen", loopback(ctl_port),
                      "--connect", loopback(sim_port), *(["--realtime"] if realtime else []),
                      *([] if plan else ["--plan-rate", "0"]), name="run")
    tmp = tempfile.TemporaryDirectory(prefix="wary-bench-loop-")
    viewer = WaryProcess("view", "--connect", loopback(sim_port), "--connect", loopback(ctl_port), "--port",
                         str(view_port), "--model", str(model_dir), "--mcap", str(Path(tmp.name) / "view.mcap"),
                         name="view") if view else None
    client = fx = None
    motions, outcomes, reasons = 0, {}, []
    mcap_rate = view_started = view_cpu = view_cpu0 = None
    try:
        sim.start()
        ctl.start()
        client = ControllerClient([loopback(sim_port), loopback(ctl_port)])
        if not (wait_until(lambda: client.pose is not None, 60) and wait_until(lambda: client.status is not None, 60)):
            raise RuntimeError("simulator or controller did not start:\n" + sim.log_text() + ctl.log_text())
        if viewer is not None:
            sys.path.insert(0, str(ROOT))
            from tests.support.foxglove_client import FoxgloveClient

            viewer.start()
            if not wait_until(lambda: "open Foxglove" in viewer.log_text(), 60):
                raise RuntimeError("wary view did not start:\n" + viewer.log_text())
            view_started, view_cpu0 = time.monotonic(), cpu_seconds(viewer.proc.pid)  # after its start-up
            fx = FoxgloveClient(view_port).start()
            if not wait_until(lambda: len(fx.channels) >= 4, 20):
                raise RuntimeError(f"the WebSocket client got no channels ({fx.error})")
        if not client.enable_and_home(30):
            raise RuntimeError(f"the arm did not home: {client.state}")
        for target in (ends[0] + np.array([0.0, 0.0, APPROACH_HEIGHT]), ends[0]):
            if not client.move_to(target, 5e-4, 30):
                raise RuntimeError("move_cp to the start did not arrive")
        wait_until(lambda: client.status["arm_problem"] == "", 5)
        client.start_recording()
        t_end = time.monotonic() + seconds
        while time.monotonic() < t_end:
            target = ends[(motions + 1) % 2]
            client.send_goal(target)
            motions += 1
            client.wait_state(("moving",), 5)
            end = client.wait_state(("holding", "stopped", "fault"), 30)
            state = "timeout" if end is None else end["state"]
            outcomes[state] = outcomes.get(state, 0) + 1
            if end is not None and end["reason"]:
                reasons.append(end["reason"])
            if state == "fault":
                break
        received = np.diff(np.array(client.servo_arrivals)) if len(client.servo_arrivals) > 1 else np.zeros(0)
        client.stop_recording()
        time.sleep(0.3)
        status = client.fresh_status(3.0) or client.status
        sim_status = client.fresh_sim_status(3.0) or {}
        seen = {t: fx.count(t) for t in fx.channels} if fx is not None else None
        if viewer is not None:
            view_cpu = (cpu_seconds(viewer.proc.pid) - view_cpu0) / (time.monotonic() - view_started)
    finally:
        if fx is not None:
            fx.close()
        if client is not None:
            client.close()
        for p in (viewer, ctl, sim):
            if p is not None:
                p.stop()
                if p is viewer and view_started is not None and (Path(tmp.name) / "view.mcap").is_file():
                    mcap_rate = (Path(tmp.name) / "view.mcap").stat().st_size / (time.monotonic() - view_started)
                p.cleanup()
        tmp.cleanup()
    run = status["loop"]["run"]
    in_stream = received[received < 0.1]  # gaps between motions are not gaps of a stream
    commands = status["loop"]["commands"]
    out = {
        "rate_hz": run["rate_hz"],
        "latency_p50_ms": run["latency_p50_ms"],
        "latency_p99_ms": run["latency_p99_ms"],
        "gap_p99_ms": run["gap_p99_ms"],
        "deadline_misses": run["deadline_misses"],
        "misses_per_1000": round(1000 * run["deadline_misses"] / commands, 3) if commands else None,
        "latency_max_ms": run["latency_max_ms"],
        "gap_max_ms": run["gap_max_ms"],
        "compute_p50_ms": run["compute_p50_ms"],
        "compute_p99_ms": run["compute_p99_ms"],
        "received_gap_p99_ms": round(1000 * float(np.percentile(in_stream, 99)), 4) if len(in_stream) else None,
        "commands": commands,
        "latency_samples": run["samples"],
        "seconds": seconds,
        "realtime": realtime,
        "plan_published": plan,
        "view": view,
        "motions": motions,
        "outcomes": outcomes,
        "stop_reasons": reasons,
        "clamped": status["counts"]["clamped"],
        "restarts": status["counts"]["restarts"],
        "dropped": status["dropped"],
        "servo_lag": status.get("servo_lag"),  # measured during the motions (wary run reports it always)
        "sim_overruns": sim_status.get("overruns"),  # the simulator itself ran > 50 ms late
        "sim_publish_hz": sim_status.get("publish_hz"),
        "ratios": {
            "rate": round(BUDGET["rate_hz"] / run["rate_hz"], 3) if run["rate_hz"] else None,
            "latency_p99": round(run["latency_p99_ms"] / BUDGET["latency_p99_ms"], 3),
            "gap_p99": round(run["gap_p99_ms"] / BUDGET["gap_p99_ms"], 3),
        },
        "loadavg_1min": round(os.getloadavg()[0], 2),
    }
    if seen is not None:
        out["websocket_messages"] = seen
        out["mcap_kB_per_s"] = None if mcap_rate is None else round(mcap_rate / 1000, 2)
        out["view_cpu_percent"] = round(100 * view_cpu, 1)  # of one core, wary view's own process
    return out


def _burn() -> None:
    """Spin forever on the last CPU (the ``--load`` burner's body)."""
    cpus = sorted(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpus[-1]})
    x = 0
    while True:
        x = (x * 1103515245 + 12345) & 0xFFFFFFFF


class Burner:
    """A process spinning on the last core while the ``with`` block runs."""

    def __enter__(self) -> Burner:
        import multiprocessing

        self.proc = multiprocessing.get_context("spawn").Process(target=_burn, daemon=True)
        self.proc.start()
        return self

    def __exit__(self, *exc) -> None:
        self.proc.kill()
        self.proc.join(5)


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of process ``pid`` so far, s (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def median_of(runs: list[dict]) -> dict:
    """The median of each compared figure over the rounds of one phase (the runs themselves go under ``runs``)."""
    return {k: float(np.median([r[k] for r in runs if r[k] is not None])) for k in COMPARED}


def spread_of(runs: list[dict]) -> dict:
    """Largest over smallest of each compared figure over the rounds of one phase: the noise between runs."""
    out = {}
    for k in COMPARED:
        v = [r[k] for r in runs if r[k] is not None]
        out[k] = round(max(v) / min(v), 3) if v and min(v) > 0 else None
    return out


def ratios(a: dict, b: dict) -> dict:
    """Figure of ``a`` over the same figure of ``b`` (1.0: the same)."""
    return {k: round(a[k] / b[k], 3) if b[k] else None for k in COMPARED}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="how long to keep the controller moving (per phase)")
    ap.add_argument("--cache-dir", type=Path, help="model cache root (default: the user cache dir)")
    ap.add_argument("--realtime", action="store_true", help="run the controller with wary run --realtime")
    ap.add_argument("--compare", action="store_true", help="no plan, plan, and plan with wary view connected")
    ap.add_argument("--rounds", type=int, default=1, help="with --compare: how many times to run the three phases")
    ap.add_argument("--load", action="store_true", help="with a CPU burner on the last core: normal and --realtime")
    args = ap.parse_args()
    if os.environ.get("WARY_SKIP_LOOP_BENCH"):
        print(json.dumps({"skipped": "WARY_SKIP_LOOP_BENCH is set"}))
        return 0

    model_dir, _ = cached_model(examples_root() / "demos", args.cache_dir)
    if args.load:
        phases = {}
        load_start = os.getloadavg()[0]
        for name, realtime in (("normal", False), ("realtime", True)):
            with Burner():
                phases[name] = run_phase(model_dir, args.seconds, realtime=realtime)
        print(json.dumps({"load": "a process spinning on the last core during each phase", "phases": phases,
                          "ratios_realtime_vs_normal": ratios(phases["realtime"], phases["normal"]),
                          "seconds_per_phase": args.seconds, "cpus": os.cpu_count(),
                          "load_average_1min_start": round(load_start, 2),
                          "load_average_1min": round(os.getloadavg()[0], 2)}))
        return 0
    if not args.compare:
        out = run_phase(model_dir, args.seconds, realtime=args.realtime)
        print(json.dumps({**out, "cpus": os.cpu_count()}))
        return 0
    runs: dict[str, list[dict]] = {p: [] for p in PHASES}
    for _ in range(args.rounds):
        for phase in PHASES:
            runs[phase].append(run_phase(model_dir, args.seconds, realtime=args.realtime, plan=phase != "no_plan",
                                         view=phase == "view"))
    medians = {p: median_of(r) for p, r in runs.items()}
    print(json.dumps({
        "phases": medians,
        "ratios": {"plan_vs_no_plan": ratios(medians["plan"], medians["no_plan"]),
                   "view_vs_plan": ratios(medians["view"], medians["plan"]),
                   "view_vs_no_plan": ratios(medians["view"], medians["no_plan"])},
        "spread": {p: spread_of(r) for p, r in runs.items()} if args.rounds > 1 else None,
        "runs": runs,
        "seconds_per_phase": args.seconds,
        "rounds": args.rounds,
        "cpus": os.cpu_count(),
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
