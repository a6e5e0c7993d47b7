"""``wary run --model MODEL_DIR``: the controller service (learned MPC streaming ``servo_cp``)."""

from __future__ import annotations

import argparse

from wary.controller.commands import options
from wary.controller.commands.stop_signals import on_stop_signals

# ServiceSettings field (the option's dest) -> its flag. Options left out keep ServiceSettings'
# defaults; the ones the help quotes are checked against it by the tests (tests/test_cli_options.py).
FLAGS = {f: "--" + f.replace("_", "-") for f in (
    "arm", "namespace", "rate", "horizon", "max_iter", "plane_origin", "servo_lag", "adapt_lag", "max_servo_lag",
    "filter_time", "stale_after", "goal_tolerance", "obstacles_key", "collision_window", "plan_rate", "arm_wait",
    "max_obstacles", "max_detections")}


def add_parser(sub) -> None:
    """Register ``wary run``."""
    summary = "run the controller service: learned MPC over Zenoh, streaming servo_cp"
    p = options.add_command(sub, "run", run, summary, """
        Listen to <arm>/measured_cp, <arm>/operating_state, scene/obstacles and controller/goal; on a goal,
        stream <arm>/servo_cp at --rate so that the arm reaches it keeping each obstacle class's learned
        distance; publish controller/status (JSON) on change and at 10 Hz. Stops streaming (the arm holds) at
        the goal, on a stale or disabled arm, and while the planned path collides. While moving it publishes
        its plan on controller/plan and each motion's nominal on controller/nominal (nav_msgs/Path).
        """)
    p.add_argument("--model", required=True, metavar="MODEL_DIR", help="model directory (wary learn)")
    options.add_arm_options(p, serves=True)
    p.add_argument("--rate", type=float, metavar="HZ", help="control rate (default 500)")
    p.add_argument("--horizon", type=int, metavar="H", help="MPC horizon in steps (default: the model's)")
    p.add_argument("--max-iter", type=int, metavar="N", help="iLQR iterations per tick (default: the model's)")
    options.add_plane_origin_option(p, "a planar model's", from_scene=False, note="; give the simulator the same")
    p.add_argument("--servo-lag", type=float, metavar="S",
                   help="setpoint -> measurement lag used by the state estimate, s (default 0.003)")
    p.add_argument("--adapt-lag", action="store_true", default=None,
                   help="use the servo lag measured during motions (reported in controller/status either way)")
    p.add_argument("--max-servo-lag", type=float, metavar="S",
                   help="the longest servo lag the measurement tries, s (default 0.1)")
    p.add_argument("--filter-time", type=float, metavar="S",
                   help="state-estimate filter time constant, s (default 0.03; 0 = raw measurements)")
    p.add_argument("--stale-after", type=float, metavar="S",
                   help="stop when no measured_cp arrived for this long, s (default 0.05)")
    p.add_argument("--goal-tolerance", type=float, metavar="M", help="arrival tolerance, m (default 0.001)")
    p.add_argument("--obstacles-key", metavar="KEY", help="perception key (default scene/obstacles)")
    p.add_argument("--max-obstacles", type=int, metavar="K",
                   help="the most obstacles in the solver: the nearest along the plan of those within the horizon's "
                        "reach (default 16; the safety check sees all within reach)")
    p.add_argument("--max-detections", type=int, metavar="N",
                   help="read at most N detections of one perception message, drop the rest with a counted warning "
                        "(default 1000)")
    p.add_argument("--collision-window", type=float, metavar="S",
                   help="a planned contact this soon is a protective stop, s (default 0.2; >= H dt: the whole horizon)")
    p.add_argument("--plan-rate", type=float, metavar="HZ",
                   help="controller/plan messages per second while moving (default 20; 0: no plan or nominal)")
    p.add_argument("--arm-wait", type=float, metavar="S",
                   help="hold a goal that arrives before the arm's first measured_cp and operating_state this long "
                        "for them, then reject it, s (default 2)")
    p.add_argument("--realtime", action="store_true",
                   help="run with real-time priority (SCHED_FIFO; needs root or CAP_SYS_NICE)")
    options.add_duration_option(p, "exit by itself after S seconds")
    options.add_network_options(p)


def settings_from_args(args: argparse.Namespace):
    """The :class:`~wary.controller.service.settings.ServiceSettings` the options give; errors name the option."""
    from wary.controller.base.validation import validate_model
    from wary.controller.service.settings import ServiceSettings

    return options.from_args(lambda **given: validate_model(ServiceSettings, given), args, FLAGS,
                             plane_origin=options.plane_origin_from_args(args))


def run(args: argparse.Namespace) -> int:
    import logging
    import os

    # Before numpy loads: OpenBLAS worker threads spin on the other core after each call, taking it
    # from the arm (or the simulator) next to the control loop; the service's matrices are tiny.
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    from wary.controller.service.node import ServiceNode

    options.arm_from_args(args)
    settings = settings_from_args(args)
    duration = options.duration_from_args(args)
    node = ServiceNode(args.model, settings, connect=args.connect, listen=args.listen, config_file=args.config)
    if args.realtime:
        from wary.controller.service.realtime import make_realtime

        why = make_realtime()
        if why:
            logging.getLogger("wary.service").warning("--realtime: staying at normal priority (%s)", why)
    try:
        with on_stop_signals(node.stop):
            node.run(duration)
    finally:
        node.close()
    return 0
