"""``wary demo [--gui]``: learn from the shipped demonstrations, simulate, control, measure, plot."""

from __future__ import annotations

import argparse

from wary.controller.commands import options


def add_parser(sub) -> None:
    """Register ``wary demo``."""
    summary = "the one-command demo: learn, start the simulator and the controller, run the cat/chair scene"
    p = options.add_command(sub, "demo", run, summary, """
        Learn from examples/planar/demos (cached after the first run), start `wary sim` with the cat/chair scene
        and `wary run` as processes (Zenoh peers on loopback), enable and home the arm, move it to the scene's
        start, send the goal, and print the figures: minimum distance per class (learned, planned, executed),
        time to goal, loop rate and latency. Writes a PNG of the executed path over the reward field, and a JSON
        of the figures beside it.
        """)
    p.add_argument("--gui", action="store_true", help="show the simulator's PyBullet window (needs a display)")
    # the defaults the help quotes are DemoOptions' (checked by tests/test_cli_options.py)
    p.add_argument("-o", "--output", metavar="OUT.png",
                   help="figure to write (default out/wary-demo.png; the JSON goes beside it)")
    p.add_argument("--demos", metavar="DIR", help="demonstrations to learn from (default examples/planar/demos)")
    p.add_argument("--scene", metavar="SCENE.yaml",
                   help="scene to run (default examples/planar/heldout/scenes/cat_chair.yaml)")
    p.add_argument("--cache-dir", metavar="DIR", help="where learned models are cached (default: user cache dir)")
    p.add_argument("--model", metavar="MODEL_DIR", help="use this model instead of learning from --demos")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from wary.controller.tasks.demo import DemoOptions, run_demo

    def path(value: str | None) -> Path | None:
        return None if value is None else Path(value)

    run_demo(DemoOptions(gui=args.gui, **options.given(
        output=path(args.output), demos=path(args.demos), scene=path(args.scene), cache_root=path(args.cache_dir),
        model=path(args.model))))
    return 0
