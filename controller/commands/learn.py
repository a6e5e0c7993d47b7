"""``wary learn DEMO_DIR -o MODEL_DIR``: learn the nominal skill and every class's reward."""

from __future__ import annotations

import argparse

from wary.controller.commands import options
from wary.controller.learning.options import DENOISERS, SKILLS, LearnOptions

# LearnOptions field (the option's dest) -> the flag that sets it; the defaults are LearnOptions'
FLAGS = {"skill": "--skill", "denoise": "--denoise", "dt": "--dt", "horizon": "--horizon", "vel": "--vel-limit",
         "acc": "--acc-limit", "learn_q": "--learn-q", "seed": "--seed"}


def add_parser(sub) -> None:
    """Register ``wary learn``."""
    d = LearnOptions
    p = options.add_command(sub, "learn", run, "learn a model from demonstrations", """
        Learn the nominal skill (NLPCA + DMP) and a reward per obstacle class (IOC) from every *.yaml
        demonstration in DEMO_DIR. Classes defined in DEMO_DIR/obstacle_classes/*.yaml (geometry, safety
        margin, ... of your own labels) take precedence over the built-in ones and are copied into the model;
        the output says, per class, what it inherited and from where. Fails before fitting if the demonstrations
        of a class pass inside its keep-out (where the controller would stop).
        """)
    p.add_argument("demo_dir", metavar="DEMO_DIR")
    p.add_argument("-o", "--output", required=True, metavar="MODEL_DIR")
    p.add_argument("--skill", choices=SKILLS, help=f"nominal skill model (default {d.skill})")
    p.add_argument("--denoise", choices=DENOISERS,
                   help=f"principal curve by NLPCA, or the time-aligned mean (ablation; default {d.denoise})")
    p.add_argument("--dt", type=float, help=f"MPC step, s (default {d.dt:g})")
    p.add_argument("--horizon", type=int, help=f"MPC horizon, steps (default {d.horizon})")
    p.add_argument("--vel-limit", dest="vel", type=float, metavar="VEL_LIMIT",
                   help=f"velocity limit, m/s (default {d.vel:g})")
    p.add_argument("--acc-limit", dest="acc", type=float, metavar="ACC_LIMIT",
                   help=f"acceleration limit, m/s^2 (default {d.acc:g})")
    p.add_argument("--learn-q", action="store_true", default=None,
                   help="also fit the shared tracking weight Q (off by default; see LearnOptions.learn_q)")
    p.add_argument("--attract", action="append", metavar="CLASS",
                   help="learn CLASS as attracting (negative weight; repeatable); by default a class attracts "
                        "when its demonstrations go towards its objects rather than away")
    p.add_argument("--repel-all", action="store_true", help="learn every class as repelling (no inference)")
    p.add_argument("--seed", type=int, help=f"seed of NLPCA (default {d.seed})")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress display")


def learn_options_from_args(args: argparse.Namespace) -> LearnOptions:
    """The :class:`LearnOptions` the options give (LearnOptions' defaults for the others); errors name the option."""
    from wary.controller.base.errors import InputError

    if args.repel_all and args.attract:
        raise InputError("give --attract or --repel-all, not both", field="--attract")
    return options.from_args(LearnOptions, args, FLAGS,
                             attract=() if args.repel_all else (tuple(args.attract) if args.attract else None))


def run(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
    from wary.controller.formats.demonstrations import load_demo_dir
    from wary.controller.learning.pipeline import learn
    from wary.controller.model.files import check_model_target, write_model

    learn_options = learn_options_from_args(args)
    console = Console(stderr=True, quiet=args.quiet)
    check_model_target(args.output)  # before the work, not after: the model replaces the directory
    demos = load_demo_dir(args.demo_dir)
    n_nom = sum(d.is_nominal for d in demos)
    console.print(f"{len(demos)} demonstrations ({n_nom} obstacle-free), {demos[0].dim}-D")
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[loss]}"),
                  TimeElapsedColumn(), console=console, transient=True) as bar:
        tasks: dict[str, int] = {}

        def progress(stage: str, i: int, n: int, value: float) -> None:
            if stage not in tasks:
                tasks[stage] = bar.add_task(stage, total=n, loss="")
            bar.update(tasks[stage], completed=i, loss=f"rms {1000 * value ** 0.5:.2f} mm")

        model = learn(demos, learn_options, progress=progress, on_stage=lambda s: console.print(f"[bold]{s}"))
    path = write_model(args.output, model)
    for name, info in model.training.get("classes", {}).items():
        p = model.classes[name]
        response = f" ({info['response']})" if "response" in info else ""
        console.print(f"  {name}{response}: weight {p.weight:.3g}, widths "
                      f"{', '.join(f'{1000 * s:.1f}' for s in p.covariance.diagonal() ** 0.5)} mm, "
                      f"fit rms {1000 * info.get('rms_m', float('nan')):.2f} mm, "
                      f"demonstrated clearance {1000 * info['demonstrated_clearance_m']:.1f} mm")
    from wary.controller.learning.class_report import origin_lines

    origins = {c: info["keys"] for c, info in model.training.get("classes", {}).items() if "keys" in info}
    if origins:
        console.print("where each class's geometry and safety margin come from:")
        for line in origin_lines(origins):
            console.print(line, highlight=False, markup=False, soft_wrap=True)
    console.print(f"default class for unknown labels: {model.default_class}")
    console.print(f"wrote {path} in {model.training['seconds']:.1f} s")
    return 0
