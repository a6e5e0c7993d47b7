"""``wary sweep [--trials N] [--jobs J] [--min-success F] [--seed S] [--gui] [--json] [--plot OUT.png]``: the sweep.

Progress on stderr (a ``rich`` bar when stderr is a terminal: trials done of N, crumbs in the pan so
far, time left; one line per trial either way). Exit status: 0 when the share of crumbs in the pan over
all trials is at least ``--min-success`` (default 0.9) and no trial touched a vase; 1 otherwise (so that
CI and scripts can rely on it); 2 for bad input, as every command.

A task's command: this module is the entry point ``sweep`` of the group ``wary.commands``
(pyproject.toml), which :mod:`wary.controller.cli` adds to ``wary``'s sub-commands.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from contextlib import contextmanager

#: The sub-command's name (the entry point's name).
name = "sweep"


def add_parser(sub) -> None:
    from wary.controller.tasks.sweep.trials import PLACEMENT_RULES

    p = sub.add_parser(
        name,
        help="the sweeping task: learn, start the simulator and the controller, sweep crumbs into the pan",
        description=(
            "Learn from examples/sweep/demos (cached after the first run), start `wary sim` with the sweep scene "
            "(a brush on the tool, a dust pan, crumbs and a vase) and `wary run` as processes, then run trials: "
            "each places 1-3 crumbs and the vase over the region the demonstrations cover and sweeps once per crumb: "
            "it lowers the brush behind the crumb nearest the pan and sends the dust pan as the goal (or a via "
            "point beside the vase when it stands on the crumb's line to the pan). Reports per "
            "trial whether each crumb ended in the pan, every touch of the vase, how far the vase moved and the "
            "time; then a summary."
        ),
    )
    p.add_argument("--trials", type=int, default=10, metavar="N", help="number of trials (default 10)")
    p.add_argument("--jobs", type=int, default=1, metavar="J",
                   help="run trials on J simulator + controller pairs at once (default 1: on a 2-core machine "
                        "one pair already uses both cores)")
    p.add_argument("--min-success", type=float, default=0.9, metavar="F",
                   help="exit with status 1 if the share of crumbs in the pan is below F (0-1, default 0.9); "
                        "any trial touching a vase exits 1 too")
    p.add_argument("--stale-after", type=float, default=None, metavar="S",
                   help="the controllers' --stale-after (s): how long without measured_cp before a stop; raise it "
                        "when J pairs share fewer than 2J cores (default wary run's, 0.25 with --gui)")
    p.add_argument("--skill", choices=("dmp", "dsgmr"), default=None,
                   help="the nominal skill to learn: the DMP or DS-GMR (default: see README, 'The sweeping task')")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the placements (default 0)")
    p.add_argument("--gui", action="store_true", help="show the simulator's PyBullet window (needs a display)")
    p.add_argument("--json", action="store_true", help="print the results as one JSON object on stdout")
    p.add_argument("--plot", metavar="OUT.png", help="write a top view of one trial (brush, crumb, vase, pan)")
    p.add_argument("--plot-trial", type=int, default=None, metavar="K",
                   help="which trial --plot draws (default 0, or the first of --only)")
    p.add_argument("--only", type=int, nargs="+", metavar="K",
                   help="run only these of the --trials drawn (e.g. to replay trial 32: --trials 33 --only 32)")
    p.add_argument("--no-focus", action="store_true",
                   help="let each stroke's controller see every crumb, not only the one the stroke is for "
                        "(the relay on sweep/obstacles passes everything)")
    p.add_argument("--placement", choices=PLACEMENT_RULES, default=PLACEMENT_RULES[0],
                   help="spread: 1-3 crumbs and the vase anywhere over the demonstrated region, the vase off the "
                        "crumbs' lines to the pan (default); demonstrated: one crumb and the vase near "
                        "demonstrated places (--jitter)")
    p.add_argument("--jitter", type=float, default=0.008, metavar="M",
                   help="with --placement demonstrated: how far (m) each object is moved from a demonstrated "
                        "place (default 0.008)")
    p.add_argument("--demos", metavar="DIR", help="demonstrations to learn from (default examples/sweep/demos)")
    p.add_argument("--scene", metavar="SCENE.yaml", help="the sweep scene (default examples/sweep/scene.yaml)")
    p.add_argument("--model", metavar="MODEL_DIR", help="use this model instead of learning (or the cached one)")
    p.add_argument("--cache-dir", metavar="DIR", help="where learned models are cached (default: user cache dir)")
    p.add_argument("-o", "--output", metavar="OUT.json", help="also write the JSON results to this file")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
    from wary.controller.base.atomic import atomic_write_text
    from wary.controller.base.errors import InputError
    from wary.controller.tasks.sweep.model import DEFAULT_SKILL
    from wary.controller.tasks.sweep.runner import SweepOptions, print_summary, run_sweep
    from wary.controller.tasks.sweep.trials import exit_status

    if args.trials < 1:
        raise InputError(f"expected at least one trial, got {args.trials}", field="--trials")
    if args.jobs < 1:
        raise InputError(f"expected at least one job, got {args.jobs}", field="--jobs")
    if not 0.0 <= args.min_success <= 1.0:
        raise InputError(f"expected a share from 0 to 1, got {args.min_success}", field="--min-success")
    if args.stale_after is not None and not args.stale_after > 0:
        raise InputError(f"expected a positive time, got {args.stale_after}", field="--stale-after")
    if args.skill is not None and args.model is not None:
        raise InputError("--skill chooses what to learn; a --model already has its skill", field="--skill")
    for k in args.only or ():
        if not 0 <= k < args.trials:
            raise InputError(f"expected trial numbers below --trials {args.trials}, got {k}", field="--only")
    plot_trial = args.plot_trial if args.plot_trial is not None else (min(args.only) if args.only else 0)
    if not 0 <= plot_trial < args.trials or (args.only and plot_trial not in args.only):
        raise InputError(f"expected a trial number below --trials {args.trials}"
                         + (" and in --only" if args.only else "") + f", got {plot_trial}", field="--plot-trial")
    opts = SweepOptions(trials=args.trials, seed=args.seed, gui=args.gui, placement=args.placement,
                        jitter=args.jitter, jobs=args.jobs,
                        cache_root=None if args.cache_dir is None else Path(args.cache_dir),
                        model=None if args.model is None else Path(args.model),
                        plot=None if args.plot is None else Path(args.plot), plot_trial=plot_trial,
                        skill=args.skill or DEFAULT_SKILL, stale_after=args.stale_after,
                        only=None if args.only is None else tuple(args.only), focus=not args.no_focus)
    if args.demos:
        opts.demos = Path(args.demos)
    if args.scene:
        opts.scene = Path(args.scene)
    console = Console(stderr=True)
    out = console if args.json else Console()
    with Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[crumbs]}"),
                  TextColumn("left"), TimeRemainingColumn(), console=console, transient=True,
                  disable=not console.is_terminal) as bar:
        task = bar.add_task("sweep", total=len(set(args.only)) if args.only else args.trials, crumbs="")

        def say(line: str) -> None:
            (console if args.json else out).print(line, markup=False, highlight=False, soft_wrap=True)

        def on_trial(finished, n, seconds) -> None:
            bar.update(task, completed=len(finished), crumbs=progress_text(finished, n, seconds))
            if not console.is_terminal:  # no live bar: the same figures on a line
                say(f"  [{len(finished)}/{n}] {progress_text(finished, n, seconds)}")

        with sigterm_as_interrupt():
            doc = run_sweep(opts, say, on_trial)
    status = exit_status(doc["summary"], args.min_success)
    doc["min_success"] = args.min_success
    doc["exit_status"] = status
    if args.output:
        atomic_write_text(args.output, json.dumps(doc, indent=1) + "\n")
    if args.json:
        print(json.dumps(doc))
    else:
        print_summary(doc, say)
    if status:
        s = doc["summary"]
        why = (f"{s['trials_touching_vase']} trial(s) touched a vase" if s["trials_touching_vase"]
               else f"crumbs in the pan {100 * (s['crumb_share'] or 0):.1f} % < "
                    f"--min-success {100 * args.min_success:g} %")
        print(f"wary sweep: {why}", file=sys.stderr)
    return status


@contextmanager
def sigterm_as_interrupt():
    """Within it, SIGTERM (``kill``, a CI runner's timeout) raises KeyboardInterrupt in the main thread, as Ctrl-C
    does: the sweep then starts no new trial, ends the current ones and stops its simulator and controller
    processes. Without it, SIGTERM ended ``wary sweep`` at once and left them running (each is in its own
    process group). Only from the main thread (Python delivers signals there); elsewhere it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def progress_text(finished, n: int, seconds: float) -> str:
    """Crumbs in the pan so far and the time left at the rate so far (finished: the trial results so far)."""
    crumbs = sum(len(r.crumbs_in_pan) for r in finished)
    ok = sum(sum(bool(v) for v in r.crumbs_in_pan.values()) for r in finished)
    touched = sum(r.vase_contacts > 0 for r in finished)
    left = seconds / len(finished) * (n - len(finished)) if finished else float("nan")
    return (f"crumbs in the pan {ok}/{crumbs}" + (f", vase touched in {touched}" if touched else "")
            + (f", {left:.0f} s left" if finished and len(finished) < n else ""))
