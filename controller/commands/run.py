"""``wary run --model MODEL_DIR``: the controller service (learned MPC streaming ``servo_cp``)."""

from __future__ import annotations

import argparse
import logging

from wary.controller.commands.stop_signals import on_stop_signals
from wary.controller.wire.session import add_network_arguments


def add_parser(sub) -> None:
    p = sub.add_parser(
        "run",
        help="run the controller service: learned MPC over Zenoh, streaming servo_cp",
        description=(
            "Listen to <arm>/measured_cp, <arm>/operating_state, scene/obstacles and controller/goal; on a goal, "
            "stream <arm>/servo_cp at --rate so that the arm reaches it keeping each obstacle class's learned "
            "distance; publish controller/status (JSON) on change and at 10 Hz. Stops streaming (the arm "
            "holds) at the goal, on a stale or disabled arm, and while the planned path collides."
        ),
    )
    p.add_argument("--model", required=True, metavar="MODEL_DIR", help="model directory (wary learn)")
    p.add_argument("--arm", default="PSM1", help="arm name, the first part of its keys (default PSM1)")
    p.add_argument("--namespace", help="prefix every key, as zenoh-bridge-ros2dds --namespace does")
    p.add_argument("--rate", type=float, default=500.0, metavar="HZ", help="control rate (default 500)")
    p.add_argument("--horizon", type=int, metavar="H", help="MPC horizon in steps (default: the model's)")
    p.add_argument("--max-iter", type=int, metavar="N", help="iLQR iterations per tick (default: the model's)")
    p.add_argument("--plane-origin", type=float, nargs=3, metavar=("X", "Y", "Z"),
                   help="where a planar model's origin sits in <arm>_base, m (default -0.05 -0.05 -0.15, "
                        "the simulator's default plane); give the simulator the same")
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
    p.add_argument("--collision-window", type=float, metavar="S",
                   help="a planned contact this soon is a protective stop, s (default 0.2; >= H dt: the whole horizon)")
    p.add_argument("--realtime", action="store_true",
                   help="run with real-time priority (SCHED_FIFO; needs root or CAP_SYS_NICE)")
    p.add_argument("--duration", type=float, metavar="S", help="exit by itself after S seconds")
    add_network_arguments(p)
    p.set_defaults(func=run)


OPTION_FIELDS = {
    "arm": "arm", "namespace": "namespace", "rate": "rate", "horizon": "horizon", "max_iter": "max_iter",
    "plane_origin": "plane_origin", "servo_lag": "servo_lag", "adapt_lag": "adapt_lag",
    "max_servo_lag": "max_servo_lag", "filter_time": "filter_time",
    "stale_after": "stale_after", "goal_tolerance": "goal_tolerance", "obstacles_key": "obstacles_key",
    "collision_window": "collision_window",
}


def settings_from_args(args: argparse.Namespace):
    """The :class:`~wary.controller.service.settings.ServiceSettings` the options give; errors name the option."""
    from wary.controller.base.errors import InputError
    from wary.controller.base.validation import validate_model
    from wary.controller.service.settings import ServiceSettings

    given = {f: getattr(args, a) for a, f in OPTION_FIELDS.items() if getattr(args, a, None) is not None}
    if "plane_origin" in given:
        given["plane_origin"] = tuple(given["plane_origin"])
    try:
        return validate_model(ServiceSettings, given)
    except InputError as exc:
        raise InputError(exc.reason, field="--" + (exc.field or "").split(".")[0].replace("_", "-")) from None


def run(args: argparse.Namespace) -> int:
    import os

    # Before numpy loads: OpenBLAS worker threads spin on the other core after each call, taking it
    # from the arm (or the simulator) next to the control loop; the service's matrices are tiny.
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    from wary.controller.base.errors import InputError
    from wary.controller.service.node import ServiceNode

    settings = settings_from_args(args)
    if args.duration is not None and not args.duration > 0:
        raise InputError(f"expected a positive duration, got {args.duration}", field="--duration")
    node = ServiceNode(args.model, settings, connect=args.connect, listen=args.listen, config_file=args.config)
    if args.realtime:
        from wary.controller.service.realtime import make_realtime

        why = make_realtime()
        if why:
            logging.getLogger("wary.service").warning("--realtime: staying at normal priority (%s)", why)
    try:
        with on_stop_signals(node.stop):
            node.run(args.duration)
    finally:
        node.close()
    return 0
