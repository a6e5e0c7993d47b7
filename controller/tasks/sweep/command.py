"""``wary sweep [--trials N] [--seed S] [--gui] [--json] [--plot OUT.png]``: the sweeping task, end to end.

A task's command: this module is the entry point ``sweep`` of the group ``wary.commands``
(pyproject.toml), which :mod:`wary.controller.cli` adds to ``wary``'s sub-commands.
"""

from __future__ import annotations

import argparse
import json
import sys

#: The sub-command's name (the entry point's name).
name = "sweep"


def add_parser(sub) -> None:
    p = sub.add_parser(
        name,
        help="the sweeping task: learn, start the simulator and the controller, sweep crumbs into the pan",
        description=(
            "Learn from examples/sweep/demos (cached after the first run), start `wary sim` with the sweep scene "
            "(a brush on the tool, a dust pan, a crumb and a vase) and `wary run` as processes, then run trials: "
            "each places the crumb and the vase near demonstrated places, lowers the brush onto the start and sends "
            "the dust pan as the goal. Reports per trial whether the crumb ended in the pan, every touch of the vase, "
            "how far the vase moved and the time; then a summary."
        ),
    )
    p.add_argument("--trials", type=int, default=10, metavar="N", help="number of trials (default 10)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the placements (default 0)")
    p.add_argument("--gui", action="store_true", help="show the simulator's PyBullet window (needs a display)")
    p.add_argument("--json", action="store_true", help="print the results as one JSON object on stdout")
    p.add_argument("--plot", metavar="OUT.png", help="write a top view of one trial (brush, crumb, vase, pan)")
    p.add_argument("--plot-trial", type=int, default=0, metavar="K", help="which trial --plot draws (default 0)")
    p.add_argument("--jitter", type=float, default=0.008, metavar="M",
                   help="how far (m) each object is moved from a demonstrated place (default 0.008)")
    p.add_argument("--demos", metavar="DIR", help="demonstrations to learn from (default examples/sweep/demos)")
    p.add_argument("--scene", metavar="SCENE.yaml", help="the sweep scene (default examples/sweep/scene.yaml)")
    p.add_argument("--model", metavar="MODEL_DIR", help="use this model instead of learning (or the cached one)")
    p.add_argument("--cache-dir", metavar="DIR", help="where learned models are cached (default: user cache dir)")
    p.add_argument("-o", "--output", metavar="OUT.json", help="also write the JSON results to this file")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from wary.controller.base.atomic import atomic_write_text
    from wary.controller.base.errors import InputError
    from wary.controller.tasks.sweep.runner import SweepOptions, print_summary, run_sweep

    if args.trials < 1:
        raise InputError(f"expected at least one trial, got {args.trials}", field="--trials")
    if not 0 <= args.plot_trial < args.trials:
        raise InputError(f"expected a trial number below --trials {args.trials}, got {args.plot_trial}",
                         field="--plot-trial")
    opts = SweepOptions(trials=args.trials, seed=args.seed, gui=args.gui, jitter=args.jitter,
                        cache_root=None if args.cache_dir is None else Path(args.cache_dir),
                        model=None if args.model is None else Path(args.model),
                        plot=None if args.plot is None else Path(args.plot), plot_trial=args.plot_trial)
    if args.demos:
        opts.demos = Path(args.demos)
    if args.scene:
        opts.scene = Path(args.scene)
    say = (lambda s: print(s, file=sys.stderr, flush=True)) if args.json else (lambda s: print(s, flush=True))
    doc = run_sweep(opts, say)
    if args.output:
        atomic_write_text(args.output, json.dumps(doc, indent=1) + "\n")
    if args.json:
        print(json.dumps(doc))
    else:
        print_summary(doc, say)
    return 0
