"""``wary demo``: learn, simulate, control and measure the cat/chair scene in one command.

1. **Learn** from the shipped planar demonstrations (``examples/planar/demos``), or reuse the
   model cached for them (:mod:`wary.controller.learning.cache`).
2. **Predict**: what ``wary plan`` gives for the scene with the same start, goal and the duration the
   service will choose (:func:`wary.controller.service.control.nominal_duration`).
3. **Start** ``wary sim`` (the scene's cat and chair as ground truth on ``scene/obstacles``) and
   ``wary run --realtime`` (real-time priority when permitted) as processes: Zenoh peers on
   loopback (the simulator and the controller each listen on a free port; the controller and this
   client connect explicitly; no router, no scouting).
4. **Drive** as a user would: enable and home the arm, ``move_cp`` to above the scene's start and
   down onto it, send the goal on ``controller/goal``, record ``measured_cp`` until the controller
   reports "holding".
5. **Report**: minimum distance per class (learned from the demonstrations, planned, executed),
   time to goal, goal error, loop rate and latency, PyBullet contacts; a PNG of the executed path
   over the reward field (and a JSON of the figures beside it). Everything is shut down at the end,
   whatever happens.

The planar task lies in the plane through :data:`DEMO_PLANE_ORIGIN` (15 cm below the RCM, centred
under it): the scene's 25 cm diagonal from start to goal is then inside the PSM's reach, which the
simulator's default plane (-0.05, -0.05, -0.15) is not for this goal.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from wary.controller.base.errors import WaryError

DEMO_PLANE_ORIGIN = (-0.10, -0.075, -0.15)
APPROACH_HEIGHT = 0.03  # m above the plane before going down onto the start
ARRIVAL_TOLERANCE = 0.002  # m: the demo passes when the arm ends this close to the goal
STARVED_NOTE = "the simulator was starved of CPU during the motion"  # a stop's message says so when it was


class DemoError(WaryError):
    """The demo could not run or did not reach its goal; the message says what happened."""


def examples_root() -> Path:
    """The shipped ``examples/planar`` folder: ``examples/`` beside ``controller/`` in a source checkout, and
    the same place, the package data ``wary/examples``, in an installed wheel."""
    return Path(__file__).resolve().parents[2] / "examples" / "planar"


@dataclass
class DemoOptions:
    """Options of ``wary demo`` (paths, the simulator's GUI, the output figure)."""

    demos: Path = field(default_factory=lambda: examples_root() / "demos")
    scene: Path = field(default_factory=lambda: examples_root() / "heldout" / "scenes" / "cat_chair.yaml")
    output: Path = Path("out/wary-demo.png")
    gui: bool = False
    cache_root: Path | None = None
    model: Path | None = None  # use this model instead of learning (or the cached one)
    plane_origin: tuple[float, float, float] = DEMO_PLANE_ORIGIN
    timeout: float = 60.0  # s for each stage (startup, homing, the motion)


def _fail(msg: str, *procs) -> DemoError:
    logs = [t for t in (p.log_tail() for p in procs) if t]
    return DemoError(msg + ("\n" + "\n".join(logs) if logs else ""))


def run_demo(opts: DemoOptions, say=print) -> dict:
    """Run the demo; returns the figures (also written as JSON beside the PNG). Raises :class:`DemoError`."""
    from wary.controller.base.atomic import atomic_write_text
    from wary.controller.client.controller import ControllerClient, wait_until
    from wary.controller.client.priority import lower_priority
    from wary.controller.client.processes import WaryProcess, came_up, free_tcp_port, loopback
    from wary.controller.client.starvation import pressure_share
    from wary.controller.formats.plane import to_base, to_plane
    from wary.controller.formats.scene import load_scene
    from wary.controller.learning.cache import cached_model
    from wary.controller.model.files import read_model
    from wary.controller.planning.figure import plot_scene
    from wary.controller.planning.plan import plan
    from wary.controller.service.control import nominal_duration
    from wary.controller.view.hint import view_hint
    from wary.obstacle_classes.catalogue import load_catalogue

    for path, what in ((opts.demos, "demonstrations folder"), (opts.scene, "scene file")):
        if not Path(path).exists():
            raise DemoError(f"{path}: the {what} is missing: this installation has no shipped examples "
                            "(a wheel of wary carries them in wary/examples); pass --demos and --scene, or --model")
    t0 = time.monotonic()
    if opts.model is not None:
        model_dir = Path(opts.model)
        say(f"model: {model_dir} (given)")
    else:
        model_dir, cached = cached_model(opts.demos, opts.cache_root, on_stage=lambda s: say(f"  learning: {s}"))
        say(f"model: {model_dir} ({'cached' if cached else f'learned in {time.monotonic() - t0:.0f} s'})")
    model = read_model(model_dir)
    catalogue = load_catalogue(model_dir)
    scene = load_scene(opts.scene)
    origin = np.array(opts.plane_origin, float)
    start, goal = np.array(scene.start, float), np.array(scene.goal, float)
    duration = nominal_duration(model, start, goal, 0.5)
    predicted = plan(model, scene.model_copy(update={"duration": duration}), catalogue)
    po = [str(v) for v in opts.plane_origin]
    sim_port, ctl_port = free_tcp_port(), free_tcp_port()
    sim = WaryProcess("sim", "--scene", str(opts.scene), "--plane-origin", *po, "--listen", loopback(sim_port),
                      *(["--gui"] if opts.gui else []), name="sim")
    # --realtime is best effort: without the permission the controller logs a warning and goes on
    ctl = WaryProcess("run", "--model", str(model_dir), "--plane-origin", *po, "--listen", loopback(ctl_port),
                      "--connect", loopback(sim_port), "--realtime", name="run")
    client = None
    try:
        sim.start()
        ctl.start()
        client = ControllerClient([loopback(sim_port), loopback(ctl_port)])
        lower_priority()  # this process only watches: its Zenoh threads must not take the arm's CPU
        say("starting the simulator and the controller ...")
        say(view_hint([loopback(sim_port), loopback(ctl_port)], model=str(model_dir)))
        # as long as each lives (processes.START_TIMEOUT): a first start after an install compiles kernels
        if not came_up(sim, lambda: client.pose is not None, opts.timeout):
            raise _fail("the simulator did not start", sim)
        if not came_up(ctl, lambda: client.status is not None, opts.timeout):
            raise _fail("the controller did not start", ctl)
        if not client.enable_and_home(opts.timeout):
            raise _fail(f"the arm did not enable and home: {client.state}", sim)
        start3 = to_base(start, origin)[0]
        goal3 = to_base(goal, origin)[0]
        say("arm enabled and homed; moving to the scene's start with move_cp")
        for target in (start3 + np.array([0.0, 0.0, APPROACH_HEIGHT]), start3):
            if not client.move_to(target, 5e-4, opts.timeout):
                raise _fail(f"move_cp to {target} did not arrive (arm at {client.position()})", sim)
        if not wait_until(lambda: client.status is not None and client.status["arm_problem"] == "", 5.0):
            raise _fail(f"the controller does not see a ready arm: {client.status['arm_problem']}", ctl)
        sim_before = client.fresh_sim_status() or {}
        contacts_before = sim_before.get("contacts", {})
        say(f"goal {np.round(goal3, 4).tolist()} m sent on controller/goal")
        client.start_recording()
        t_goal = time.monotonic()
        client.send_goal(goal3)
        if client.wait_state(("moving", "holding", "stopped", "fault"), 5.0) is None:
            raise _fail("the controller did not react to the goal", ctl)
        end = client.wait_state(("holding", "stopped", "fault"), duration + opts.timeout)
        t_arrival = time.monotonic() - t_goal
        path3 = client.stop_recording()
        if end is None:
            raise _fail(f"the controller did not finish within {duration + opts.timeout:.0f} s", ctl)
        time.sleep(0.3)
        final = client.position()
        status = client.fresh_status() or end
        sim_status = client.fresh_sim_status() or {}
    finally:
        if client is not None:
            client.close()
        ctl_log = ctl.cleanup()
        sim.cleanup()
    if end["state"] != "holding":
        raise DemoError(f"the controller stopped before the goal: {end['state']}: {end['reason']}"
                        f"{_load_note(sim_before, sim_status)}\n{ctl_log[-2000:]}")
    path = to_plane(path3, origin)
    labels = [o.class_name for o in scene.obstacles]
    executed = {lab: float(np.min(np.linalg.norm(path - np.array(o.position), axis=1)))
                for lab, o in zip(labels, scene.obstacles, strict=True)}
    planned = dict(zip(predicted.labels, (float(c) for c in predicted.clearances), strict=True))
    learned = {c: info.get("demonstrated_clearance_m") for c, info in (model.training or {}).get("classes", {}).items()}
    contacts = {k: v - contacts_before.get(k, 0) for k, v in sim_status.get("contacts", {}).items()}
    loop = status["loop"]["run"]
    figures = {
        "model": str(model_dir),
        "scene": str(opts.scene),
        "classes": {lab: {"class": cls, "learned_m": learned.get(cls), "planned_m": planned.get(lab),
                          "executed_m": executed[lab]} for lab, cls in zip(predicted.labels, predicted.classes,
                                                                           strict=True)},
        "time_to_goal_s": status.get("time_to_goal_s") or t_arrival,
        "nominal_duration_s": duration,
        "goal_error_m": float(np.linalg.norm(final - goal3)),
        "loop": loop,
        "clamped": status["counts"]["clamped"],
        "contacts": contacts,
        "dropped": status["dropped"],
        "cpu_pressure": pressure_share(sim_before, sim_status),  # share of the motion a task waited for a CPU
        "executed_path_m": np.round(path, 7).tolist(),  # measured_cp in task coordinates, as received
    }
    out = Path(opts.output)
    from wary.controller.planning.field import scene_terms

    plot_scene(out, nominal=predicted.nominal.x, Q=np.diag(model.q),
               terms=scene_terms(model, scene, model_dir, predicted.nominal.x),
               obstacles=list(zip(predicted.labels, predicted.positions, strict=True)), planned=predicted.trajectory.p,
               walls=[np.array(w) for w in scene.walls], extra=[("executed (simulated PSM)", path)],
               title="wary demo: executed path on the simulated da Vinci")
    atomic_write_text(out.with_suffix(".json"), json.dumps(figures) + "\n")
    _print_figures(figures, say)
    say(f"wrote {out} and {out.with_suffix('.json')}")
    if figures["goal_error_m"] > ARRIVAL_TOLERANCE:
        raise DemoError(f"the arm ended {1000 * figures['goal_error_m']:.1f} mm from the goal")
    if any(contacts.values()):
        raise DemoError(f"the arm touched an obstacle in the simulator: {contacts}")
    return figures


def _load_note(before: dict, after: dict) -> str:
    """What the simulator said about its CPU while the arm moved, for a stop's message."""
    from wary.controller.client.starvation import pressure_share, starvation_evidence

    evidence = starvation_evidence(before, after)
    share = pressure_share(before, after)
    pressure = "" if share is None else f"; a task of this computer waited for a CPU {100 * share:.0f} % of the time"
    if evidence is None:
        return f"\n(the simulator reports it kept its schedule meanwhile{pressure})"
    return (f"\n{STARVED_NOTE}: {evidence}{pressure}; on a computer this loaded the simulated arm falls behind "
            "its commands (close other work, or run it again)")


def _mm(x) -> str:
    return "   -   " if x is None else f"{1000 * x:6.1f} mm"


def _print_figures(f: dict, say) -> None:
    say("")
    say("minimum distance to each obstacle (tool tip to obstacle centre):")
    say(f"  {'obstacle':10s} {'learned':>10s} {'planned':>10s} {'executed':>10s}  vs plan")
    for lab, c in f["classes"].items():
        name = lab if lab == c["class"] else f"{lab} ({c['class']})"
        rel = "" if not c["planned_m"] else f"{100 * (c['executed_m'] / c['planned_m'] - 1):+5.1f} %"
        say(f"  {name:10s} {_mm(c['learned_m']):>10s} {_mm(c['planned_m']):>10s} {_mm(c['executed_m']):>10s}  {rel}")
    say("  (learned: mean over the demonstrations; planned: wary plan on the model dynamics; "
        "executed: measured_cp of the simulated arm)")
    loop = f["loop"]
    say(f"time to goal {f['time_to_goal_s']:.2f} s (nominal {f['nominal_duration_s']:.2f} s), "
        f"goal error {1000 * f['goal_error_m']:.2f} mm")
    say(f"control loop: {loop['rate_hz']} Hz, measured_cp -> servo_cp latency p50 {loop['latency_p50_ms']} ms, "
        f"p99 {loop['latency_p99_ms']} ms; gap p99 {loop['gap_p99_ms']} ms; "
        f"deadline misses {loop['deadline_misses']}; clamped setpoints {f['clamped']}")
    say(f"PyBullet contacts with obstacles: {sum(f['contacts'].values())}")
