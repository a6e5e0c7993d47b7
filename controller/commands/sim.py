"""``wary sim``: the simulated da Vinci PSM (PyBullet), serving the dVRK wire contract over Zenoh.

This is the only controller module that imports the simulator; the controller itself talks to
any arm, simulated or real, through the wire contract alone.
"""

from __future__ import annotations

import argparse

from wary.controller.commands import options
from wary.controller.commands.stop_signals import on_stop_signals


def add_parser(sub) -> None:
    """Register ``wary sim``."""
    p = options.add_command(sub, "sim", run, "run the simulated da Vinci PSM (PyBullet) on the wire contract", """
        Run the simulated da Vinci PSM: PyBullet physics at 1 kHz, serving the same Zenoh keys and ROS 2 CDR
        messages as a dVRK behind zenoh-bridge-ros2dds. It starts DISABLED (send 'enable' and 'home' on
        <arm>/state_command) unless --enabled. Headless unless --gui; in the GUI, arrow keys and PageUp/PageDown
        (or u/j) move the tool, h homes, e/d enable/disable.
        """)
    p.add_argument("--scene", metavar="FILE", help="scene YAML: obstacles, walls, start, goal, plane_origin")
    p.add_argument("--classes", action="append", default=[], metavar="DIR",
                   help="a folder holding obstacle_classes/ (a model directory, a demonstrations folder): each "
                        "scene object is built with its class's geometry (default: a sphere of its size); repeatable")
    p.add_argument("--gui", action="store_true", help="open the PyBullet window (needs a display)")
    # the default is SimConfig's (checked by tests/test_cli_options.py)
    p.add_argument("--rate", type=float, metavar="HZ", help="measured_cp rate (default 500)")
    options.add_arm_options(p, serves=True)
    p.add_argument("--enabled", action="store_true", help="start ENABLED and homed instead of DISABLED")
    options.add_plane_origin_option(p, "a 2-D scene's", from_scene=True)
    p.add_argument("--at-start", action="store_true", help="start with the tool tip at the scene's start")
    options.add_duration_option(p, "stop by itself after S seconds")
    options.add_network_options(p)


def run(args: argparse.Namespace) -> int:
    """Start the simulator and serve until SIGINT/SIGTERM (or --duration)."""
    from wary.sim.node import SimConfig, SimNode

    arm, namespace = options.arm_from_args(args)
    extra = {}
    if args.classes:
        from pathlib import Path

        from wary.controller.base.errors import InputError
        from wary.sim.class_bodies import class_geometry_hook

        for d in args.classes:
            if not Path(d).is_dir():
                raise InputError(f"{d}: no such folder (expected one holding obstacle_classes/)", field="--classes")

        extra["geometry_for"] = class_geometry_hook(args.classes)
    cfg = SimConfig.with_scene_file(
        args.scene,
        arm=arm,
        namespace=namespace,
        enabled=args.enabled,
        gui=args.gui,
        at_start=args.at_start,
        connect=list(args.connect),
        listen=list(args.listen),
        zenoh_config_file=args.config,
        **extra,
        **options.given(rate=options.check_positive(args.rate, "--rate"),
                        plane_origin=options.plane_origin_from_args(args), duration=options.duration_from_args(args)),
    )
    node = SimNode(cfg)
    from wary.controller.view.hint import view_hint

    print(view_hint(list(args.listen) or list(args.connect), config=args.config,
                    arm=arm if arm != SimConfig.arm else None), flush=True)
    try:
        with on_stop_signals(node.stop):
            node.run()
    finally:
        node.close()
    return 0
