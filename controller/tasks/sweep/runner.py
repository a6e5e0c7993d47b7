"""``wary sweep``: the sweeping task on the simulated da Vinci, through the whole stack, for many trials.

1. **Learn** the model from the sweep demonstrations (``examples/sweep/demos``; cached, :mod:`.model`):
   the nominal sweep, ``vase`` (repels) and ``crumb`` (attracts: inferred from the demonstrations,
   see :func:`wary.controller.learning.pipeline.response_signs`; a ``push`` term with the task's crumb
   class's standoff and catch, :mod:`.classes`, its weight and covariance learned).
2. **Start** ``wary sim`` with the sweep scene (brush, pan, loose crumb and vase) and ``wary run``
   with the model as processes, Zenoh peers on loopback, the same way ``wary demo`` does: one pair,
   or ``jobs`` pairs on their own ports that share the trials (:mod:`.pool`; the placements are drawn
   in trial order first, so trial k is the same for any number of pairs).
3. **Each trial**, as an operator would: lift the brush (``move_cp``) 5 cm above the start, ask the
   simulator to put the objects at the trial's places (``<arm>/sim/place_objects``, :mod:`.trials`;
   by default 1-3 crumbs and the vase over the demonstrated region), then sweep once per crumb
   (:mod:`.passes`): lower the brush onto the table behind the crumb nearest the pan still out of
   it, send the dust pan goal on ``controller/goal`` (or a via point beside a vase that stands on the
   crumb's line to the pan, :func:`.passes.next_pass`) and wait for the controller to finish
   (``holding``, or ``stopped`` after settling; a protective stop is a pause, not an end). Meanwhile
   the stroke's controller sees only that crumb of the crumbs (and every other object): this process
   relays ``scene/obstacles`` to it on ``sweep/obstacles`` without the others (``focus``). Then lift the
   brush, look at the objects (a crumb the brush still pressed against the pan's floor or a wall
   counts once it is let go), and the next crumb, until every crumb is in the pan, no crumb left
   has a way clear of the vase, or ``EXTRA_PASSES`` passes beyond one per crumb and one per via
   point are spent. If the controller
   stops for a transient reason (the arm's state went stale, a tracking error: this 2-core machine
   is shared), the goal is sent again from where the arm is, at
   most ``MAX_RESUMES`` times in a trial, and the trial reports it. Only the controller moves the arm
   while it sweeps. The trial is scored from the simulator's ``<arm>/sim/objects`` report: each
   crumb in the pan, every touch of the vase, how far the vase moved, the time the controller swept.
4. **Report** per trial and a summary (JSON with ``--json``), and optionally a top view of one trial
   (:mod:`.figure`). Everything is shut down at the end, whatever happens (a first Ctrl-C or SIGTERM lets
   the current trial end, a second stops the processes at once: :mod:`.pool`).
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from wary.controller.base.errors import WaryError
from wary.controller.tasks.sweep.model import DEFAULT_SKILL
from wary.controller.tasks.sweep.passes import next_pass, tip_keepouts
from wary.controller.tasks.sweep.pool import run_pooled
from wary.controller.tasks.sweep.scene import CRUMB, brush_extent, carry_heading
from wary.controller.tasks.sweep.trials import (
    PLACEMENT_RULES,
    ObjectPlacement,
    TrialResult,
    demonstrated_places,
    draw_trials,
    score,
    summarise,
    thin_path,
)
from wary.controller.tasks.sweep.wire import FOCUS_KEY

LIFT = 0.05  # m above the plane while the objects are placed and between passes
TRANSIT_STEP = 0.03  # m: moves above the table go in move_cp steps this long (see _transit)
PAUSE_PREFIXES = ("protective stop", "scene/obstacles: malformed")  # stopped, but the motion resumes
ARRIVE_TOLERANCE = 0.001  # m, for move_cp onto the start
TRANSIENT_PREFIXES = ("arm state stale", "tracking error")  # stops worth sending the goal again for
MAX_RESUMES = 3
EXTRA_PASSES = 1  # passes a trial may make beyond one per crumb (:mod:`.passes`)
GUI_STALE_AFTER = 0.25  # s, wary run --stale-after with --gui (default 0.05)


class SweepError(WaryError):
    """The sweep could not run (a process died, the arm did not come up); the message says what happened."""


def examples_root() -> Path:
    """The shipped ``examples/sweep`` folder: beside ``controller/`` in a checkout, ``wary/examples`` in a wheel."""
    return Path(__file__).resolve().parents[3] / "examples" / "sweep"


@dataclass
class SweepOptions:
    """Options of ``wary sweep``: what to run, how many trials, where the placements come from, outputs.

    ``placement``: the rule (:data:`.trials.PLACEMENT_RULES`). ``jitter``, ``min_gap``: m (:mod:`.trials`).
    ``timeout``: s per stage.
    ``stale_after``: the controllers' ``--stale-after`` (s; None: theirs, or ``GUI_STALE_AFTER`` with ``gui``).
    ``skill``: the nominal skill learned (``dmp``, ``dsgmr``; not used with ``model``).
    ``plot``: a PNG of trial ``plot_trial`` (None: no figure). ``jobs``: simulator + controller pairs
    running trials at once (:mod:`.pool`; each pair on its own loopback ports). ``only``: run just these
    trials of the ``trials`` drawn (ascending; None: all), to replay a placement. ``focus``: each
    stroke's controller sees, of the crumbs, only the one the stroke is for (the orchestrator relays
    ``scene/obstacles`` on ``sweep/obstacles``, :mod:`.wire`); False: every crumb, as before.
    """

    demos: Path = field(default_factory=lambda: examples_root() / "demos")
    scene: Path = field(default_factory=lambda: examples_root() / "scene.yaml")
    trials: int = 10
    seed: int = 0
    gui: bool = False
    placement: str = PLACEMENT_RULES[0]
    jitter: float = 0.008
    min_gap: float = 0.035
    cache_root: Path | None = None
    model: Path | None = None
    plot: Path | None = None
    plot_trial: int = 0
    timeout: float = 30.0
    jobs: int = 1
    skill: str = DEFAULT_SKILL
    stale_after: float | None = None
    only: tuple[int, ...] | None = None
    focus: bool = True


def _fail(msg: str, *procs) -> SweepError:
    logs = [t for t in (p.log_tail() for p in procs) if t]
    return SweepError(msg + ("\n" + "\n".join(logs) if logs else ""))


def _terminal(status: dict | None, goals: int) -> bool:
    if status is None or status["counts"]["goals"] < goals:
        return False
    state, reason = status["state"], status.get("reason", "")
    if state in ("holding", "fault"):
        return True
    return state == "stopped" and not reason.startswith(PAUSE_PREFIXES)


@dataclass
class _Stack:
    sim: object
    ctl: object
    client: object
    workspace: tuple[np.ndarray, np.ndarray] | None = None  # the model's box, task coordinates (m)
    avoid: tuple = ()  # boxes where no pass may set the tip down (passes.tip_keepouts of the pan's walls)
    max_heading: float | None = None  # rad: the steepest run-up (scene.carry_heading of the brush and a crumb)
    square_heading: float | None = None  # rad: run-ups this steep (the brush's V half angle) come first


def run_sweep(opts: SweepOptions, say: Callable[[str], None] = print,
              on_trial: Callable[[list[TrialResult], int, float], None] | None = None) -> dict:
    """Run the trials; returns ``{"summary": ..., "trials": [...], ...}``. Raises :class:`SweepError`.

    ``on_trial(finished, n, seconds)``: after each trial, the trials finished so far (in the order they
    finished), the number of trials and the seconds since the first pair was ready (for a progress display).
    """
    from wary.controller.base.errors import InputError
    from wary.controller.client.processes import WaryProcess, free_tcp_port, loopback
    from wary.controller.formats.demonstrations import load_demo_dir
    from wary.controller.formats.plane import plane_origin_of, to_base, to_plane
    from wary.controller.formats.scene import load_scene
    from wary.controller.tasks.sweep.client import SweepClient
    from wary.controller.tasks.sweep.model import sweep_model
    from wary.controller.tasks.sweep.scene import sweep_setup

    for path, what in ((opts.demos, "demonstrations folder"), (opts.scene, "scene file")):
        if not Path(path).exists():
            raise SweepError(f"{path}: the {what} is missing: this installation has no shipped examples "
                             "(a wheel of wary carries them in wary/examples); pass --demos and --scene")
    if opts.trials < 1:
        raise InputError(f"expected at least one trial, got {opts.trials}", field="--trials")
    scene = load_scene(opts.scene)
    setup = sweep_setup(scene)
    if setup is None:
        raise InputError("not a sweeping-task scene (no sweep: section)", file=opts.scene, field="sweep")
    origin = plane_origin_of(scene)
    t0 = time.monotonic()
    if opts.model is not None:
        model_dir = Path(opts.model)
    else:
        model_dir, cached = sweep_model(opts.demos, opts.cache_root, on_stage=lambda s: say(f"  learning: {s}"),
                                        skill=opts.skill)
        say(f"model: {model_dir} ({'cached' if cached else f'learned in {time.monotonic() - t0:.0f} s'})")
    places = demonstrated_places(load_demo_dir(opts.demos))
    workspace = _workspace(model_dir)
    avoid = tuple(tip_keepouts(setup.pan.walls(), brush_extent(setup.brush)))
    crumb = setup.object_for(CRUMB)
    max_heading = None if crumb is None else carry_heading(setup.brush, crumb)
    objects = [(f"{o.class_name}_{i}", o.class_name) for i, o in enumerate(scene.obstacles)
               if setup.object_for(o.class_name) is not None]
    if not objects:
        raise InputError("the scene has no loose objects to sweep", file=opts.scene, field="obstacles")
    start, goal = np.array(scene.start, float), np.array(scene.goal, float)
    rng = np.random.default_rng(opts.seed)
    # drawn in trial order before any trial runs: trial k is the same whatever --jobs is
    try:
        draws = draw_trials(rng, opts.placement, opts.trials, objects, places, start=start, goal=goal,
                            jitter=opts.jitter, min_gap=opts.min_gap, line_clearance=_line_clearance(setup))
    except ValueError as exc:
        raise InputError(str(exc), file=opts.scene, field="obstacles") from None
    start3, goal3 = to_base(start, origin)[0], to_base(goal, origin)[0]
    po = [str(v) for v in origin]
    runs = list(range(opts.trials)) if opts.only is None else sorted(set(opts.only))
    jobs = max(1, min(opts.jobs, len(runs)))
    figure_data: dict = {}
    logs: dict[int, str] = {}
    relayed: dict[int, tuple[int, int]] = {}  # each pair's scene/obstacles relayed to its controller, narrowed
    t_trials = [0.0]
    ports = [(free_tcp_port(), free_tcp_port()) for _ in range(jobs)]  # in one thread: never the same twice

    @contextmanager
    def pair(j: int):
        sim_port, ctl_port = ports[j]
        sim = WaryProcess("sim", "--scene", str(opts.scene), "--plane-origin", *po, "--listen", loopback(sim_port),
                          *(["--gui"] if opts.gui else []), name=f"sim{j}" if jobs > 1 else "sim")
        # A PyBullet window (software OpenGL on this machine) takes a core: the arm's state then arrives
        # late now and then, so with --gui the controller waits longer before calling it stale.
        stale_after = opts.stale_after if opts.stale_after is not None else (GUI_STALE_AFTER if opts.gui else None)
        stale = [] if stale_after is None else ["--stale-after", str(stale_after)]
        ctl = WaryProcess("run", "--model", str(model_dir), "--plane-origin", *po, "--listen", loopback(ctl_port),
                          "--connect", loopback(sim_port), *stale, "--obstacles-key", FOCUS_KEY,
                          name=f"run{j}" if jobs > 1 else "run")
        client = None
        with lock:
            started.extend((sim, ctl))
        try:
            sim.start()
            ctl.start()
            client = SweepClient([loopback(sim_port), loopback(ctl_port)], focus_class=CRUMB)
            stack = _Stack(sim, ctl, client, workspace, avoid, max_heading, setup.brush.v_angle)
            _wait_up(stack, opts.timeout)
            if not client.enable_and_home(opts.timeout):
                raise _fail(f"the arm did not enable and home: {client.state}", sim)
            with lock:
                if not t_trials[0]:
                    t_trials[0] = time.monotonic()

            def one(i: int) -> TrialResult:
                k = runs[i]
                res, data = _trial(stack, k, draws[k], origin, start3, goal3, opts, to_base, to_plane)
                res.pair = j
                if k == opts.plot_trial:
                    figure_data["data"] = data
                return res

            yield one
        finally:
            if client is not None:
                relayed[j] = (client.relayed, client.narrowed)
                client.close()
            logs[j] = ctl.cleanup()
            sim.cleanup()

    lock = threading.Lock()
    started: list = []  # every pair's processes, for a second Ctrl-C / SIGTERM (pool.run_pooled's on_abort)

    def abort() -> None:
        say("interrupted again: stopping the simulator and controller processes now")
        with lock:
            procs = list(started)
        for p in procs:
            p.stop(2.0)

    say(f"starting {jobs} simulator and controller pair(s); {len(runs)} trial(s)"
        + ("" if opts.only is None else f" of {opts.trials} ({', '.join(map(str, runs))})") + f", seed {opts.seed}")

    def done(k: int, j: int, res: TrialResult) -> None:
        finished.append(res)
        say(_trial_line(res))
        if on_trial is not None:
            on_trial(finished, len(runs), time.monotonic() - (t_trials[0] or time.monotonic()))

    finished: list[TrialResult] = []
    results = run_pooled(len(runs), jobs, pair, done, abort)
    ctl_log = "\n".join(logs[j] for j in sorted(logs) if logs[j])
    summary = summarise(results)
    doc = {"summary": summary, "trials": [r.as_dict() for r in results], "model": str(model_dir),
           "scene": str(opts.scene), "seed": opts.seed, "placement": opts.placement, "jitter_m": opts.jitter,
           "jobs": jobs, "only": runs if opts.only is not None else None,
           "focus": opts.focus, "obstacles_relayed": sum(r for r, _ in relayed.values()),
           "obstacles_narrowed": sum(n for _, n in relayed.values()),
           "skill": _skill_kind(model_dir)}
    if opts.plot is not None and "data" in figure_data:
        from wary.controller.tasks.sweep.figure import plot_trial

        shown = next(r for r in results if r.index == opts.plot_trial)
        plot_trial(opts.plot, scene, figure_data["data"], shown, model_dir)
        doc["figure"] = str(opts.plot)
        say(f"wrote {opts.plot}")
    if any(r.end_state == "fault" for r in results):
        say("controller log (last lines):\n" + "\n".join(ctl_log.splitlines()[-20:]))
    return doc


def _line_clearance(setup) -> float:
    """The vase's least distance to a crumb's line to the goal (m): its radius plus the brush's half width."""
    from wary.controller.tasks.sweep.scene import VASE

    vase = setup.object_for(VASE)
    if vase is None:
        return setup.brush.width / 2
    radius = getattr(vase, "radius", None)
    if radius is None:
        radius = float(np.max(vase.extents()[:2])) / 2
    return float(radius) + setup.brush.width / 2


def _workspace(model_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    """The model's workspace box (lower, upper) in task coordinates, m: where the controller accepts the tool."""
    from wary.controller.model.files import read_model

    limits = read_model(model_dir).settings.limits
    return np.asarray(limits.lower, float), np.asarray(limits.upper, float)


def _skill_kind(model_dir: Path) -> str:
    """The nominal skill's kind a model records (``skill.yaml``'s ``skill.kind``)."""
    from wary.controller.model.files import read_model

    return read_model(model_dir).skill.kind


def _wait_up(stack: _Stack, timeout: float) -> None:
    """Wait for the simulator and the controller to come up: as long as each lives, up to
    :data:`~wary.controller.client.processes.START_TIMEOUT` (its first start after an install compiles
    kernels) or ``timeout`` s if longer; a process that exits fails at once."""
    from wary.controller.client.controller import wait_until
    from wary.controller.client.processes import came_up

    c = stack.client
    if not came_up(stack.sim, lambda: c.pose is not None, timeout):
        raise _fail("the simulator did not start", stack.sim)
    if not wait_until(lambda: c.objects is not None, timeout):
        raise _fail("the simulator publishes no sim/objects: is the scene a sweeping-task scene?", stack.sim)
    if not came_up(stack.ctl, lambda: c.status is not None, timeout):
        raise _fail("the controller did not start", stack.ctl)


def _alive(stack: _Stack) -> None:
    for p, what in ((stack.sim, "simulator"), (stack.ctl, "controller")):
        if not p.alive():
            raise _fail(f"the {what} exited", p)


def _trial(stack: _Stack, k: int, placements: list[ObjectPlacement], origin, start3, goal3, opts: SweepOptions,
           to_base, to_plane) -> tuple[TrialResult, dict]:
    from wary.controller.client.controller import wait_until
    from wary.controller.client.starvation import starvation_evidence
    from wary.controller.service.goals import fmt_mm

    c = stack.client
    up = np.array([0.0, 0.0, LIFT])
    _lift(stack, k, opts, start3[2])
    if not _transit(c, start3 + up, opts.timeout):
        raise _fail(f"trial {k}: move_cp above the start did not arrive (arm at {c.position()})", stack.sim)
    seq = k + 1
    c.place(seq, {p.id: (to_base(p.xy, origin)[0], p.yaw) for p in placements})
    if c.wait_placed(seq, opts.timeout) is None:
        _alive(stack)
        raise _fail(f"trial {k}: the simulator did not place the objects", stack.sim)
    active = [p.id for p in placements if p.cls == CRUMB and not p.parked]
    vases = [p.id for p in placements if p.cls != CRUMB]
    workspace = stack.workspace
    before = c.fresh_status() or c.status
    pauses = before["counts"]["pauses"]
    sim_before = c.sim_status  # the latest (1 Hz); its counters only grow
    c.start_recording()
    resumes: list[str] = []
    passes: list[dict] = []
    failed = ""
    t_sweeping = 0.0
    end, taken, report = None, True, None
    stuck = ""
    budget = len(active) + EXTRA_PASSES
    n = -1
    while n + 1 < budget:
        n += 1
        report = c.fresh_objects()
        if report is None:
            raise _fail(f"trial {k}: no sim/objects report", stack.sim)
        where = {o["id"]: to_plane(np.array([o["position"]]), origin)[0] for o in report["objects"]}
        left = {cid: where[cid] for cid in active if not _in_pan(report, cid)}
        if n and not left:
            break
        target, start, to = next_pass(left, [where[v] for v in vases], to_plane(goal3[None], origin)[0],
                                      to_plane(start3[None], origin)[0], bounds=workspace, avoid=stack.avoid,
                                      max_heading=stack.max_heading, square_heading=stack.square_heading)
        if target is None:  # no way to any crumb left that keeps off the vase: no more passes
            stuck = f"no way clear of the vase to {', '.join(sorted(left))}"
            break
        s3, to3 = to_base(start, origin)[0], to_base(to, origin)[0]
        if opts.focus:
            c.focus(target)  # from the next scene/obstacles (10 Hz) on; the moves to the start take longer
        if target is not None and not np.allclose(to3, goal3):
            # a via point: the crumb's pass to the pan comes after it (one more pass, at most one per crumb)
            budget = min(budget + 1, 2 * len(active) + EXTRA_PASSES)
        if not _transit(c, s3 + up, opts.timeout):
            raise _fail(f"trial {k}: move_cp above pass {n}'s start did not arrive (arm at {c.position()})", stack.sim)
        if not c.move_to(s3, ARRIVE_TOLERANCE, opts.timeout):
            # set down on something (a crumb, the pan): this trial's failure, not the stack's; lifted again
            failed = f"pass {n}: move_cp onto its start {fmt_mm(start)} did not arrive (arm at {c.position()})"
            _lift(stack, k, opts, start3[2])
            break
        if not wait_until(lambda: c.status is not None and c.status["arm_problem"] == "", 5.0):
            raise _fail(f"trial {k}: the controller does not see a ready arm: {c.status and c.status['arm_problem']}",
                        stack.ctl)
        t_goal = time.monotonic()
        while True:
            end, taken = _send_goal(stack, to3, opts.timeout)
            if taken is None:
                raise _fail(f"trial {k}: the controller did not take the goal", stack.ctl)
            reason = "" if end is None else end.get("reason", "")
            if (end is not None and end["state"] == "stopped" and reason.startswith(TRANSIENT_PREFIXES)
                    and len(resumes) < MAX_RESUMES):
                resumes.append(reason)
                time.sleep(0.2)
                continue
            break
        t_pass = time.monotonic() - t_goal
        t_sweeping += t_pass
        passes.append({"crumb": target, "start": [round(float(v), 5) for v in start],
                       "goal": [round(float(v), 5) for v in to], "time_s": round(t_pass, 3),
                       "end_state": end["state"] if end is not None else "timeout"})
        _alive(stack)
        if end is None or end["state"] == "fault":
            break
        # a stop ends with the controller's brake streaming setpoints: a move_cp now would be overridden
        wait_until(lambda: c.status is not None and not c.status.get("braking"), 5.0)
        time.sleep(0.3)  # let the objects come to rest
        # lifted before the objects are judged: a crumb the brush holds against the pan's floor or wall, or
        # on its bristles' edge, is not lying in the pan (its bottom is above the floor) until it is let go
        _lift(stack, k, opts, start3[2])
        time.sleep(0.3)
    c.focus(None)
    path3 = c.stop_recording()
    _alive(stack)
    report = c.fresh_objects()
    if report is None:
        raise _fail(f"trial {k}: no sim/objects report", stack.sim)
    # the strokes: the tool on the table (the lifts and the moves between passes are above it)
    on_table = path3[np.abs(path3[:, 2] - start3[2]) < LIFT / 4] if len(path3) else path3
    tool = to_plane(on_table, origin) if len(on_table) else np.zeros((0, 2))
    if end is None and stuck and not passes:
        state, reason = (c.status or {}).get("state", "?"), stuck
    elif end is None:
        state = (c.status or {}).get("state", "?")
        reason = "timeout" if taken else f"goal rejected: {(c.status or {}).get('reason', '')}"
    else:
        state, reason = end["state"], end.get("reason", "") or stuck
    res = score(k, placements, report, lambda p: to_plane(p, origin), time_s=t_sweeping, end_state=state,
                end_reason=reason, protective_stops=(c.status or before)["counts"]["pauses"] - pauses,
                tool_path=tool)
    res.resumes = resumes
    res.passes = passes
    res.starved = starvation_evidence(sim_before, c.sim_status)
    if end is None and not (stuck and not passes):
        res.error = reason
    if failed:
        res.error = failed
    tracks = {p.id: to_plane(c.track(p.id), origin) if len(c.track(p.id)) else np.zeros((0, 2)) for p in placements}
    res.crumb_paths = {p.id: thin_path(tracks[p.id]) for p in placements if p.cls == CRUMB and not p.parked}
    strokes = _strokes(path3, start3[2], origin, to_plane)
    return res, {"tool": tool, "strokes": strokes, "tracks": tracks, "placements": placements, "report": report}


def _in_pan(report: dict, oid: str) -> bool:
    return any(o["id"] == oid and o["in_pan"] for o in report["objects"])


def _lift(stack: _Stack, k: int, opts: SweepOptions, z: float) -> None:
    """Lift the brush ``LIFT`` m straight up from where it is, unless it is that high above the plane's ``z`` already
    (m, base frame)."""
    c = stack.client
    here = c.position()
    if here[2] < z + LIFT - 0.002 and not c.move_to(here + np.array([0.0, 0.0, LIFT]), ARRIVE_TOLERANCE,
                                                    opts.timeout):
        raise _fail(f"trial {k}: lifting the brush did not arrive (arm at {c.position()})", stack.sim)


def _transit(c, target: np.ndarray, timeout: float) -> bool:
    """Move the lifted brush to ``target`` (3,) m in straight steps of at most ``TRANSIT_STEP``; whether it arrived.

    The simulator's (and the dVRK's) ``move_cp`` interpolates in joint space: about the remote centre of
    motion one 17 cm move at 5 cm above the plane sags by up to 39 mm in the middle, which would drag the
    brush (hanging 20 mm below the tip) through the vase; in 3 cm steps the sag stays under 3 mm.
    """
    here = c.position()
    n = max(1, int(np.ceil(np.linalg.norm((target - here)[:2]) / TRANSIT_STEP)))
    for i in range(1, n + 1):
        if not c.move_to(here + (target - here) * i / n, ARRIVE_TOLERANCE, timeout):
            return False
    return True


def _strokes(path3: np.ndarray, z: float, origin, to_plane) -> list[np.ndarray]:
    """The recorded tool path (n, 3) m cut into its strokes on the table (each (m, 2) m, plane coordinates)."""
    if not len(path3):
        return []
    low = np.abs(path3[:, 2] - z) < LIFT / 4
    out, cur = [], []
    for p, is_low in zip(path3, low, strict=True):
        if is_low:
            cur.append(p)
        elif cur:
            out.append(cur)
            cur = []
    if cur:
        out.append(cur)
    return [to_plane(np.array(s), origin) for s in out if len(s) > 1]


def _send_goal(stack: _Stack, goal3: np.ndarray, timeout: float) -> tuple[dict | None, bool | None]:
    """Send the goal; returns (the controller's final status or None on timeout, whether it took the goal).

    ``taken`` is None when the controller neither accepted nor rejected the goal within 5 s.
    """
    from wary.controller.client.controller import wait_until

    c = stack.client
    now = c.fresh_status() or c.status
    goals, rejected = now["counts"]["goals"], now["counts"]["rejected"]
    c.send_goal(goal3)
    if not wait_until(lambda: c.status["counts"]["goals"] > goals or c.status["counts"]["rejected"] > rejected, 5.0):
        _alive(stack)
        return None, None
    if c.status["counts"]["goals"] <= goals:
        return None, False
    ok = wait_until(lambda: _terminal(c.status, goals + 1) or not stack.ctl.alive(), timeout, 0.005)
    return (c.status if ok else None), True


def _trial_line(r: TrialResult) -> str:
    crumbs = ", ".join(f"{k} {'in the pan' if v else 'NOT in the pan'}" for k, v in r.crumbs_in_pan.items())
    touches = r.vase_contacts
    dist = "" if r.min_vase_distance_m is None else f", closest to the vase {1000 * r.min_vase_distance_m:.1f} mm"
    end = r.end_state + (f" ({r.end_reason})" if r.end_reason else "")
    return (f"trial {r.index:3d}: {crumbs}; vase touched {touches} steps, moved "
            f"{1000 * max(r.vase_displacement_m.values(), default=0.0):.2f} mm{dist}; {r.time_s:.2f} s; {end}"
            + (f"; goal sent again {len(r.resumes)}x after: {'; '.join(r.resumes)}" if r.resumes else "")
            + (f"; ERROR {r.error}" if r.error else ""))


def print_summary(doc: dict, say: Callable[[str], None] = print) -> None:
    """The summary in words."""
    s = doc["summary"]
    say("")
    say(f"{s['trials']} trials: crumbs in the pan {s['crumbs_in_pan']} of {s['crumbs']} "
        f"({100 * (s['crumb_share'] or 0):.1f} %), every crumb of the trial in {s['crumb_in_pan']} trials, "
        f"vase touched in {s['trials_touching_vase']} ({s['vase_contact_steps']} physics steps), "
        f"vase moved at most {1000 * (s['vase_displacement_max_m'] or 0):.2f} mm")
    t = s["time_s"]
    say(f"time per sweep {t['mean']:.2f} s (min {t['min']:.2f}, max {t['max']:.2f}); closest approach to a vase "
        f"{1000 * (s['min_vase_distance_m'] or 0):.1f} mm (tool tip to axis); protective stops "
        f"{s['protective_stops']}; end states {json.dumps(s['end_states'])}")
