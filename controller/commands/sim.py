"""``wary sim``: the simulated da Vinci PSM (PyBullet), serving the dVRK wire contract over Zenoh.

This is the only controller module that imports the simulator; the controller itself talks to
any arm, simulated or real, through the wire contract alone.
"""

from __future__ import annotations

import argparse

from wary.controller.commands.stop_signals import on_stop_signals
from wary.controller.wire.session import add_network_arguments


def add_parser(subparsers) -> None:
    """Register ``wary sim``."""
    p = subparsers.add_parser(
        "sim",
        help="run the simulated da Vinci PSM (PyBullet) on the wire contract",
        description=(
            "Run the simulated da Vinci PSM: PyBullet physics at 1 kHz, serving the same Zenoh "
            "keys and ROS 2 CDR messages as a dVRK behind zenoh-bridge-ros2dds. It starts "
            "DISABLED (send 'enable' and 'home' on <arm>/state_command) unless --enabled. "
            "Headless unless --gui; in the GUI, arrow keys and PageUp/PageDown (or u/j) move "
            "the tool, h homes, e/d enable/disable."
        ),
    )
    p.add_argument(
        "--scene", metavar="FILE", help="scene YAML: obstacles, walls, start, goal, plane_origin"
    )
    p.add_argument("--gui", action="store_true", help="open the PyBullet window (needs a display)")
    p.add_argument(
        "--rate", type=float, default=500.0, metavar="HZ", help="measured_cp rate (default 500)"
    )
    p.add_argument(
        "--arm", default="PSM1", help="arm name, the first part of its keys (default PSM1)"
    )
    p.add_argument("--namespace", help="prefix every key, as zenoh-bridge-ros2dds --namespace does")
    p.add_argument(
        "--enabled", action="store_true", help="start ENABLED and homed instead of DISABLED"
    )
    p.add_argument(
        "--plane-origin",
        type=float,
        nargs=3,
        metavar=("X", "Y", "Z"),
        help="where a 2-D scene's origin sits in <arm>_base, m "
        "(default: the scene's, else -0.05 -0.05 -0.15)",
    )
    p.add_argument(
        "--at-start", action="store_true", help="start with the tool tip at the scene's start"
    )
    p.add_argument("--duration", type=float, metavar="S", help="stop by itself after S seconds")
    add_network_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Start the simulator and serve until SIGINT/SIGTERM (or --duration)."""
    from wary.controller.base.errors import InputError
    from wary.sim.node import SimConfig, SimNode

    if not args.rate > 0:
        raise InputError(f"expected a positive rate, got {args.rate}", field="--rate")
    cfg = SimConfig.with_scene_file(
        args.scene,
        arm=args.arm,
        namespace=args.namespace,
        rate=args.rate,
        enabled=args.enabled,
        gui=args.gui,
        plane_origin=tuple(args.plane_origin) if args.plane_origin else None,
        at_start=args.at_start,
        connect=list(args.connect),
        listen=list(args.listen),
        zenoh_config_file=args.config,
        duration=args.duration,
    )
    node = SimNode(cfg)
    try:
        with on_stop_signals(node.stop):
            node.run()
    finally:
        node.close()
    return 0
