"""``wary demo [--gui]``: learn from the shipped demonstrations, simulate, control, measure, plot."""

from __future__ import annotations

import argparse


def add_parser(sub) -> None:
    p = sub.add_parser(
        "demo",
        help="the one-command demo: learn, start the simulator and the controller, run the cat/chair scene",
        description=(
            "Learn from examples/planar/demos (cached after the first run), start `wary sim` with the cat/chair "
            "scene and `wary run` as processes (Zenoh peers on loopback), enable and home the arm, move it to "
            "the scene's start, send the goal, and print the figures: minimum distance per class (learned, "
            "planned, executed), time to goal, loop rate and latency. Writes a PNG of the executed path over "
            "the reward field, and a JSON of the figures beside it."
        ),
    )
    p.add_argument("--gui", action="store_true", help="show the simulator's PyBullet window (needs a display)")
    p.add_argument("-o", "--output", default="out/wary-demo.png", metavar="OUT.png",
                   help="figure to write (default out/wary-demo.png; the JSON goes beside it)")
    p.add_argument("--demos", metavar="DIR", help="demonstrations to learn from (default examples/planar/demos)")
    p.add_argument("--scene", metavar="SCENE.yaml",
                   help="scene to run (default examples/planar/heldout/scenes/cat_chair.yaml)")
    p.add_argument("--cache-dir", metavar="DIR", help="where learned models are cached (default: user cache dir)")
    p.add_argument("--model", metavar="MODEL_DIR", help="use this model instead of learning from --demos")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from wary.controller.tasks.demo import DemoOptions, run_demo

    opts = DemoOptions(output=Path(args.output), gui=args.gui,
                       cache_root=None if args.cache_dir is None else Path(args.cache_dir),
                       model=None if args.model is None else Path(args.model))
    if args.demos:
        opts.demos = Path(args.demos)
    if args.scene:
        opts.scene = Path(args.scene)
    run_demo(opts)
    return 0
