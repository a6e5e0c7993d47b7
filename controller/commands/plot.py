"""``wary plot``: the learned reward field with demonstrations and planned paths (paper Fig. 2-4)."""

from __future__ import annotations

import argparse

from wary.controller.commands import options


def add_parser(sub) -> None:
    """Register ``wary plot``."""
    p = options.add_command(sub, "plot", run, "draw the learned reward field with demonstrations and paths")
    p.add_argument("--model", required=True, metavar="MODEL_DIR")
    p.add_argument("--scene", metavar="SCENE.yaml", help="scene to draw (default: the first demonstration's)")
    p.add_argument("--demos", nargs="*", default=[], metavar="DEMO.yaml", help="demonstrations to overlay")
    p.add_argument("--path", nargs="*", default=[], metavar="PATH.csv", help="paths (t,x,y[,z] CSV) to overlay")
    p.add_argument("--no-plan", action="store_true", help="do not run wary plan on the scene")
    p.add_argument("-o", "--output", required=True, metavar="OUT.png")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    import numpy as np
    from wary.controller.base.errors import InputError
    from wary.controller.formats.demonstrations import load_demonstration, read_trajectory_csv
    from wary.controller.formats.scene import Scene, load_scene
    from wary.controller.model.files import read_model
    from wary.controller.planning.field import scene_terms
    from wary.controller.planning.figure import plot_scene
    from wary.controller.planning.plan import catalogue_for, plan

    model = read_model(args.model)
    demos = [load_demonstration(p) for p in args.demos]
    if args.scene:
        scene = load_scene(args.scene)
    elif demos:
        d = demos[0]
        scene = Scene(start=tuple(d.x[0]), goal=tuple(d.x[-1]), duration=d.duration, obstacles=d.obstacles)
    else:
        raise InputError("give --scene or at least one --demos file to draw", field="--scene")
    result = None if args.no_plan else plan(model, scene, catalogue_for(args.model))
    nominal = result.nominal.x if result else model.skill.rollout(np.array(scene.start), np.array(scene.goal),
                                                                 scene.duration or model.duration,
                                                                 model.settings.dt).x
    extra = [(Path(p).stem, read_trajectory_csv(Path(p))[1]) for p in args.path]
    plot_scene(args.output, nominal=nominal, Q=np.diag(model.q), terms=scene_terms(model, scene, args.model, nominal),
               obstacles=[(o.class_name, np.array(o.position)) for o in scene.obstacles],
               planned=None if result is None else result.trajectory.p, demos=[d.x for d in demos],
               walls=[np.array(w) for w in scene.walls], title=Path(args.scene or args.demos[0]).stem, extra=extra)
    print(f"wrote {args.output}")
    return 0
