"""``wary plot``: the learned reward field with demonstrations and planned paths (paper Fig. 2-4)."""

from __future__ import annotations

import argparse


def add_parser(sub) -> None:
    p = sub.add_parser("plot", help="draw the learned reward field with demonstrations and paths")
    p.add_argument("--model", required=True, metavar="MODEL_DIR")
    p.add_argument("--scene", metavar="SCENE.yaml", help="scene to draw (default: the first demonstration's)")
    p.add_argument("--demos", nargs="*", default=[], metavar="DEMO.yaml", help="demonstrations to overlay")
    p.add_argument("--path", nargs="*", default=[], metavar="PATH.csv", help="paths (t,x,y[,z] CSV) to overlay")
    p.add_argument("--no-plan", action="store_true", help="do not run wary plan on the scene")
    p.add_argument("-o", "--output", required=True, metavar="OUT.png")
    p.set_defaults(func=run)


def scene_terms(model, scene, model_dir, nominal):
    """(weight, world precision, position) of each scene obstacle's Gaussian term, for the field."""
    from ..obstacle_terms import HorizonObstacles
    from ..planning import catalogue_for, scene_obstacles

    horizon = HorizonObstacles(scene_obstacles(scene), catalogue_for(model_dir), model.dim, model.settings.horizon)
    horizon.orient(nominal)
    anchors = horizon.centre_anchors()  # a class with a standoff is centred behind its object
    return [(w, P, a if f in ("centre", "push") else o.position) for w, P, o, a, f in
            zip(horizon.weight, horizon.precision, horizon.obstacles, anchors, horizon.feature, strict=True)]


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    import numpy as np

    from ..demonstrations import load_demonstration, read_trajectory_csv
    from ..errors import InputError
    from ..model_files import read_model
    from ..planning import catalogue_for, plan
    from ..plotting import plot_scene
    from ..scene import Scene, load_scene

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
