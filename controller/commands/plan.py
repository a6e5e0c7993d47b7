"""``wary plan SCENE.yaml --model MODEL_DIR -o OUT.csv [--plot OUT.png]``: the closed loop, no simulator."""

from __future__ import annotations

import argparse

from wary.controller.commands import options


def add_parser(sub) -> None:
    """Register ``wary plan``."""
    p = options.add_command(sub, "plan", run, "plan a scene with a learned model (model dynamics, no simulator)")
    p.add_argument("scene", metavar="SCENE.yaml")
    p.add_argument("--model", required=True, metavar="MODEL_DIR")
    p.add_argument("-o", "--output", required=True, metavar="OUT.csv", help="planned path, header t,x,y[,z]")
    p.add_argument("--plot", metavar="OUT.png", help="also draw the reward field and the path")


def run(args: argparse.Namespace) -> int:
    import numpy as np
    from wary.controller.base.atomic import atomic_write_text
    from wary.controller.formats.demonstrations import HEADERS
    from wary.controller.formats.scene import load_scene
    from wary.controller.model.files import read_model
    from wary.controller.planning.plan import catalogue_for, plan

    model = read_model(args.model)
    scene = load_scene(args.scene)
    result = plan(model, scene, catalogue_for(args.model), scene_file=args.scene)
    traj = result.trajectory
    lines = [",".join(HEADERS[model.dim])]
    for t, p in zip(traj.t, traj.p, strict=True):
        lines.append(",".join([f"{t:.4f}", *(f"{v:.7f}" for v in p)]))
    atomic_write_text(args.output, "\n".join(lines) + "\n")
    for label, cls, c in zip(result.labels, result.classes, result.clearances, strict=True):
        as_cls = "" if label == cls else f" (as {cls})"
        print(f"{label}{as_cls}: minimum clearance {1000 * c:.1f} mm")
    print(f"goal error {1000 * result.goal_error:.2f} mm; wrote {args.output}")
    if args.plot:
        from wary.controller.planning.field import scene_terms
        from wary.controller.planning.figure import plot_scene

        plot_scene(args.plot, nominal=result.nominal.x, Q=np.diag(model.q), terms=scene_terms(model, scene, args.model,
                   result.nominal.x), obstacles=list(zip(result.labels, result.positions, strict=True)),
                   planned=traj.p, walls=[np.array(w) for w in scene.walls], title=f"wary plan {args.scene}")
        print(f"wrote {args.plot}")
    return 0
