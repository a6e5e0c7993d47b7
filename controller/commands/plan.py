"""``wary plan SCENE.yaml --model MODEL_DIR -o OUT.csv [--plot OUT.png] [--max-time S]``: the closed loop, no simulator.

The loop runs until the tool is at the goal and at rest (at most ``--max-time``, default three
nominal durations) and prints the arrival time and the goal error. Exit status 0 when it arrived;
1, with the reason, when the goal was rejected up front (outside the model's workspace, or inside
an obstacle's keep-out: nothing is written) or the loop did not arrive (settled short, or out of
time: the path is written all the same); 2 for bad input. A goal inside an obstacle's reach is
planned and said before the path (``note: ...``).
"""

from __future__ import annotations

import argparse
import sys

from wary.controller.commands import options


def add_parser(sub) -> None:
    """Register ``wary plan``."""
    p = options.add_command(sub, "plan", run, "plan a scene with a learned model (model dynamics, no simulator)")
    p.add_argument("scene", metavar="SCENE.yaml")
    p.add_argument("--model", required=True, metavar="MODEL_DIR")
    p.add_argument("-o", "--output", required=True, metavar="OUT.csv", help="planned path, header t,x,y[,z]")
    p.add_argument("--plot", metavar="OUT.png", help="also draw the reward field and the path")
    p.add_argument("--max-time", type=float, metavar="S",
                   help="longest closed loop, s (default: three times the nominal duration)")


def run(args: argparse.Namespace) -> int:
    import numpy as np
    from wary.controller.base.atomic import atomic_write_text
    from wary.controller.formats.demonstrations import HEADERS
    from wary.controller.formats.scene import load_scene
    from wary.controller.model.files import read_model
    from wary.controller.planning.plan import REJECTED, catalogue_for, plan

    model = read_model(args.model)
    scene = load_scene(args.scene)
    result = plan(model, scene, catalogue_for(args.model), scene_file=args.scene, max_time=args.max_time)
    if result.outcome == REJECTED:
        print(f"wary plan: {result.reason}", file=sys.stderr)
        return 1
    for claim in result.claims:
        print(f"note: {claim.describe()}")
    traj = result.trajectory
    lines = [",".join(HEADERS[model.dim])]
    for t, p in zip(traj.t, traj.p, strict=True):
        lines.append(",".join([f"{t:.4f}", *(f"{v:.7f}" for v in p)]))
    atomic_write_text(args.output, "\n".join(lines) + "\n")
    for label, cls, c in zip(result.labels, result.classes, result.clearances, strict=True):
        as_cls = "" if label == cls else f" (as {cls})"
        print(f"{label}{as_cls}: minimum clearance {1000 * c:.1f} mm")
    if result.arrived:
        print(f"arrived at t = {result.arrival_time:.2f} s (nominal {result.duration:.2f} s), "
              f"goal error {1000 * result.goal_error:.2f} mm; wrote {args.output}")
    else:
        print(f"wrote {args.output}")
    if args.plot:
        from wary.controller.planning.field import scene_terms
        from wary.controller.planning.figure import plot_scene

        plot_scene(args.plot, nominal=result.nominal.x, Q=np.diag(model.q), terms=scene_terms(model, scene, args.model,
                   result.nominal.x), obstacles=list(zip(result.labels, result.positions, strict=True)),
                   planned=traj.p, walls=[np.array(w) for w in scene.walls], title=f"wary plan {args.scene}")
        print(f"wrote {args.plot}")
    if not result.arrived:
        print(f"wary plan: {result.reason}", file=sys.stderr)
        return 1
    return 0
