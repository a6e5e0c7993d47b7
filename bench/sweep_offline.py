"""Sweep trials without processes or Zenoh: the service's pure control step and the simulator's world in one loop.

    python bench/sweep_offline.py --model MODEL_DIR [--trials 50] [--seed 0] [--jitter 0.008]

A tuning tool, not the task's measurement (that is ``wary sweep``, through the real stack). It steps
the same :class:`wary.controller.service.control.Controller` that ``wary run`` runs, every 2 ms of
simulated time, against the same PyBullet world and arm behaviour that ``wary sim`` serves
(``measured_cp`` every tick, ``scene/obstacles`` every 100 ms, as the simulator publishes them),
synchronously and faster than real time, so that a change of the demonstrations, the classes or
the physics can be judged on many trials in a few minutes, deterministically (no scheduling
noise). Prints one JSON object: the same summary as ``wary sweep``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def run_trial(model, catalogue, scene, placements, *, seconds: float = 12.0, passes: int = 1,
              per_crumb: bool = True, log=None):
    """One trial of up to ``passes`` sweeps (one more per via point, ``next_pass``; the next only while a crumb of
    the trial is out of the pan); returns (final sim/objects report, controller state, reason, time s, tool path
    (n, 2), tracks, passes made). Between passes the arm is put back on the start at rest (the stack lifts it over
    the table). log: called with a line per pass (its crumb, start and goal), or None."""
    from wary.controller.formats.plane import plane_origin_of, to_base, to_plane
    from wary.controller.service.control import Controller
    from wary.controller.service.inputs import ArmSample, DetectionsSample, GoalSample, Inputs, PoseSample
    from wary.controller.service.settings import ServiceSettings
    from wary.controller.tasks.sweep.wire import Placement
    from wary.controller.wire.codec import Detection
    from wary.sim import kinematics as kin
    from wary.sim.arm import ArmBehaviour
    from wary.sim.layout import layout_scene
    from wary.sim.world import World

    origin = plane_origin_of(scene)
    layout = layout_scene(scene)
    q0 = kin.inverse_kinematics(layout.start).q
    world = World(layout, q0=q0)
    ids = {f"{o.class_name}_{i}": i for i, o in enumerate(layout.obstacles)}
    world.rig.place(1, [Placement(ids[p.id], to_base(p.xy, origin)[0][:2], p.yaw) for p in placements])
    world.step(300)
    from wary.controller.tasks.sweep.passes import next_pass, tip_keepouts
    from wary.controller.tasks.sweep.scene import CRUMB, brush_extent, carry_heading, sweep_setup

    setup = sweep_setup(scene)
    avoid = tip_keepouts(setup.pan.walls(), brush_extent(setup.brush))
    max_heading = carry_heading(setup.brush, setup.object_for(CRUMB))  # as the runner

    active = [p.id for p in placements if p.cls == "crumb" and not p.parked]
    vases = [p.id for p in placements if p.cls == "vase"]
    q_start = q0
    goal = GoalSample(to_base(np.array(scene.goal), origin)[0], 0.0, 1)
    path = []
    tracks: dict[str, list] = {f"{o.class_name}_{i}": [] for i, o in enumerate(layout.obstacles)}
    state, reason = "idle", ""
    t_total = 0.0
    made = 0
    try:
        budget = passes
        while made < budget:
            made += 1
            if per_crumb:
                pos = to_plane(world.obstacle_positions(), origin)
                here = {o["id"]: o for o in world.rig.report(0.0)["objects"]}
                left = {c: pos[ids[c]] for c in active if not here[c]["in_pan"]}
                lim = model.settings.limits
                cid, s, to = next_pass(left, [pos[ids[v]] for v in vases], np.array(scene.goal),
                                       np.array(scene.start), bounds=(lim.lower, lim.upper), avoid=avoid,
                                       max_heading=max_heading, square_heading=setup.brush.v_angle)
                if cid is None:  # no way clear of the vase to any crumb left (as the runner)
                    made -= 1
                    break
                goal = GoalSample(to_base(to, origin)[0], 0.0, made)
                if cid is not None and not np.allclose(to, scene.goal):
                    budget = min(budget + 1, passes + len(active))  # a via point: its pass to the pan follows
                if log is not None:
                    log(f"  pass {made}: {cid} from {np.round(s * 1000, 1).tolist()} mm to "
                        f"{np.round(to * 1000, 1).tolist()} mm; left "
                        + str({k: np.round(v * 1000, 1).tolist() for k, v in left.items()}))
                q_start = kin.inverse_kinematics(to_base(s, origin)[0]).q
            if made > 1 or per_crumb:
                world.reset_joints(q_start)
                world.rig.reset()
                world.step(50)
            arm = ArmBehaviour(q_start, enabled=True, dt=world.time_step)
            ctl = Controller(model, catalogue, ServiceSettings(plane_origin=tuple(origin)))
            t, seq, dets, t_end = 0.0, 0, None, None
            while t < seconds:
                q, _ = world.joint_state()
                pose = kin.forward_kinematics(q)
                seq += 1
                if seq % 50 == 1:
                    pos = world.obstacle_positions()
                    dets = DetectionsSample(tuple(Detection(o.class_name, pos[i], o.size, id=f"{o.class_name}_{i}")
                                                  for i, o in enumerate(layout.obstacles)), t, seq)
                    for i, o in enumerate(layout.obstacles):
                        tracks[f"{o.class_name}_{i}"].append(pos[i])
                inp = Inputs(PoseSample(pose[:3, 3], kin.rotation_to_quaternion(pose[:3, :3]), t, t, seq),
                             ArmSample("ENABLED", True, False, t), dets, goal)
                cmd = ctl.tick(inp, t)
                if cmd is not None:
                    arm.servo_cp(cmd.position, t)
                path.append(pose[:3, 3])
                for _ in range(2):
                    q, _ = world.joint_state()
                    q_set, qd_set = arm.update(q, t)
                    world.set_joint_targets(q_set, qd_set)
                    world.step()
                    t += world.time_step
                state, reason = ctl.state, ctl.reason
                if state in ("holding", "fault") or (state == "stopped" and not reason.startswith("protective")):
                    t_end = t
                    break
            t_total += t_end if t_end is not None else t
            world.step(300)
            report = world.rig.report(t_total)
            by_id = {o["id"]: o for o in report["objects"]}
            if all(by_id[c]["in_pan"] for c in active):
                break
        report = world.rig.report(t_total)
    finally:
        world.close()
    tracks = {k: to_plane(np.array(v).reshape(-1, 3), origin) for k, v in tracks.items()}
    return report, state, reason, t_total, to_plane(np.array(path), origin), tracks, made


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", required=True)
    ap.add_argument("--demos", default=str(ROOT / "examples" / "sweep" / "demos"))
    ap.add_argument("--scene", default=str(ROOT / "examples" / "sweep" / "scene.yaml"))
    ap.add_argument("--trials", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jitter", type=float, default=0.008)
    ap.add_argument("--placement", choices=("spread", "demonstrated"), default="spread")
    ap.add_argument("--passes", type=int, default=None, help="sweeps per trial at most (default: one per crumb)")
    ap.add_argument("--from-start", action="store_true", help="every pass from P_I, not from behind a crumb")
    ap.add_argument("--verbose", action="store_true", help="one line per trial on stderr")
    ap.add_argument("--plot", help="top view of the trials in --plot-trial, %%d is the trial number")
    ap.add_argument("--plot-trial", type=int, nargs="*", default=[0])
    ap.add_argument("--only", type=int, nargs="*", metavar="K",
                    help="run only these trials (the placements of the others are drawn, not run)")
    args = ap.parse_args(argv)

    from wary.controller.formats.demonstrations import load_demo_dir
    from wary.controller.formats.plane import plane_origin_of
    from wary.controller.formats.scene import load_scene
    from wary.controller.model.files import read_model
    from wary.controller.tasks.sweep.scene import sweep_setup
    from wary.controller.tasks.sweep.trials import demonstrated_places, draw_trials, score, summarise
    from wary.obstacle_classes.catalogue import load_catalogue

    scene = load_scene(args.scene)
    origin = plane_origin_of(scene)
    model = read_model(args.model)
    catalogue = load_catalogue(args.model)
    places = demonstrated_places(load_demo_dir(args.demos))
    objects = [(f"{o.class_name}_{i}", o.class_name) for i, o in enumerate(scene.obstacles)
               if sweep_setup(scene).object_for(o.class_name) is not None]
    rng = np.random.default_rng(args.seed)
    from wary.controller.formats.plane import to_plane

    results = []
    t0 = time.perf_counter()
    for k in range(max(args.only) + 1 if args.only else args.trials):
        pl = draw_trials(rng, args.placement, 1, objects, places, start=np.array(scene.start),
                         goal=np.array(scene.goal), jitter=args.jitter)[0]
        if args.only and k not in args.only:
            continue
        n_crumbs = sum(p.cls == "crumb" and not p.parked for p in pl)
        report, state, reason, t, path, tracks, made = run_trial(
            model, catalogue, scene, pl, passes=args.passes or n_crumbs + 1, per_crumb=not args.from_start,
            log=(lambda m: print(m, file=sys.stderr)) if args.verbose else None)
        res = score(k, pl, report, lambda p: to_plane(p, origin), time_s=t, end_state=state, end_reason=reason,
                    tool_path=path)
        results.append(res)
        if args.plot and k in args.plot_trial:
            from wary.controller.tasks.sweep.figure import plot_trial

            out = Path(args.plot.replace("%d", str(k)))
            plot_trial(out, scene, {"tool": path, "tracks": tracks, "placements": pl}, res, args.model)
        if args.verbose:
            print(k, "ok" if res.success else "FAIL", f"passes {made}", res.placements, res.crumb_final,
                  res.vase_contacts, state, reason[:50], file=sys.stderr, flush=True)
    out = {"bench": "sweep_offline", "model": args.model, "seed": args.seed, "jitter_m": args.jitter,
           "wall_s": round(time.perf_counter() - t0, 1), "summary": summarise(results),
           "failures": [r.as_dict() for r in results if not r.success]}
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
