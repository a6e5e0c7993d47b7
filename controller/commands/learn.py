"""``wary learn DEMO_DIR -o MODEL_DIR``: learn the nominal skill and every class's reward."""

from __future__ import annotations

import argparse


def add_parser(sub) -> None:
    p = sub.add_parser("learn", help="learn a model from demonstrations",
                       description="Learn the nominal skill (NLPCA + DMP) and a reward per obstacle class (IOC) "
                                   "from every *.yaml demonstration in DEMO_DIR.")
    p.add_argument("demo_dir", metavar="DEMO_DIR")
    p.add_argument("-o", "--output", required=True, metavar="MODEL_DIR")
    p.add_argument("--skill", choices=("dmp", "dsgmr"), default="dmp", help="nominal skill model (default dmp)")
    p.add_argument("--denoise", choices=("nlpca", "mean"), default="nlpca",
                   help="principal curve by NLPCA, or the time-aligned mean (ablation)")
    p.add_argument("--dt", type=float, default=0.02, help="MPC step, s (default 0.02)")
    p.add_argument("--horizon", type=int, default=30, help="MPC horizon, steps (default 30)")
    p.add_argument("--vel-limit", type=float, default=0.25, help="velocity limit, m/s (default 0.25)")
    p.add_argument("--acc-limit", type=float, default=3.0, help="acceleration limit, m/s^2 (default 3)")
    p.add_argument("--learn-q", action="store_true",
                   help="also fit the shared tracking weight Q (off by default; see LearnOptions.learn_q)")
    p.add_argument("--attract", action="append", metavar="CLASS",
                   help="learn CLASS as attracting (negative weight; repeatable); by default a class attracts "
                        "when its demonstrations go towards its objects rather than away")
    p.add_argument("--repel-all", action="store_true", help="learn every class as repelling (no inference)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("-q", "--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
    from wary.controller.base.errors import InputError
    from wary.controller.formats.demonstrations import load_demo_dir
    from wary.controller.learning.pipeline import LearnOptions, learn
    from wary.controller.model.files import check_model_target, write_model

    if args.repel_all and args.attract:
        raise InputError("give --attract or --repel-all, not both", field="--attract")
    console = Console(stderr=True, quiet=args.quiet)
    check_model_target(args.output)  # before the work, not after: the model replaces the directory
    demos = load_demo_dir(args.demo_dir)
    n_nom = sum(d.is_nominal for d in demos)
    console.print(f"{len(demos)} demonstrations ({n_nom} obstacle-free), {demos[0].dim}-D")
    options = LearnOptions(skill=args.skill, denoise=args.denoise, dt=args.dt, horizon=args.horizon,
                           vel=args.vel_limit, acc=args.acc_limit, seed=args.seed,
                           learn_q=args.learn_q,
                           attract=() if args.repel_all else (tuple(args.attract) if args.attract else None))
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[loss]}"),
                  TimeElapsedColumn(), console=console, transient=True) as bar:
        tasks: dict[str, int] = {}

        def progress(stage: str, i: int, n: int, value: float) -> None:
            if stage not in tasks:
                tasks[stage] = bar.add_task(stage, total=n, loss="")
            bar.update(tasks[stage], completed=i, loss=f"rms {1000 * value ** 0.5:.2f} mm")

        model = learn(demos, options, progress=progress, on_stage=lambda s: console.print(f"[bold]{s}"))
    path = write_model(args.output, model)
    for name, info in model.training.get("classes", {}).items():
        p = model.classes[name]
        response = f" ({info['response']})" if "response" in info else ""
        console.print(f"  {name}{response}: weight {p.weight:.3g}, widths "
                      f"{', '.join(f'{1000 * s:.1f}' for s in p.covariance.diagonal() ** 0.5)} mm, "
                      f"fit rms {1000 * info.get('rms_m', float('nan')):.2f} mm, "
                      f"demonstrated clearance {1000 * info['demonstrated_clearance_m']:.1f} mm")
    console.print(f"default class for unknown labels: {model.default_class}")
    console.print(f"wrote {path} in {model.training['seconds']:.1f} s")
    return 0
