"""``wary view``: a live Foxglove view of the arm and the controller, and optionally an MCAP log of it."""

from __future__ import annotations

import argparse

from wary.controller.commands import options
from wary.controller.commands.stop_signals import on_stop_signals
from wary.controller.view.hint import DEFAULT_PORT


def add_parser(sub) -> None:
    """Register ``wary view``."""
    summary = "serve a live Foxglove view (WebSocket) of the arm, the obstacles, the plan and the reward field"
    p = options.add_command(sub, "view", run, summary, f"""
        Subscribe to <arm>/measured_cp, scene/obstacles, controller/status, controller/plan and controller/nominal
        and serve them to the Foxglove app over its WebSocket protocol (open Foxglove, Open connection, Foxglove
        WebSocket, ws://HOST:{DEFAULT_PORT}): /tf (<arm>_base -> tool), /wary/scene (the instrument, each obstacle in
        its class's colour with its geometry and keep-out zone, the plan, the nominal, the tip's trail),
        /wary/reward (the learned reward field, with --model) and /wary/status (the controller's status). A
        separate process: the controller does not know it is there. With --mcap it also records everything to
        an MCAP file that Foxglove opens later (written as FILE.partial, renamed to FILE at exit).
        """)
    p.add_argument("--port", type=int, default=DEFAULT_PORT,
                   help="WebSocket port (default %(default)s; 0: any free port)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default %(default)s; 0.0.0.0 lets other computers connect, "
                        "without authentication)")
    p.add_argument("--mcap", metavar="FILE", help="also record everything to this MCAP file (never overwritten)")
    p.add_argument("--model", metavar="MODEL_DIR",
                   help="the controller's model: its obstacle classes and reward field (default: built-in classes, "
                        "no reward field)")
    p.add_argument("--obstacles-key", metavar="KEY", help="perception key (default scene/obstacles)")
    p.add_argument("--rate", type=float, metavar="HZ", help="frames per second (default 20)")
    p.add_argument("--trail", type=float, metavar="S", help="length of the tip's trail, s (default 5)")
    p.add_argument("--nice", type=int, default=10, metavar="N",
                   help="lower the view's scheduling priority by N, so that beside the controller it yields the "
                        "CPU (default %(default)s; 0 keeps it)")
    options.add_arm_options(p)
    options.add_duration_option(p, "exit by itself after S seconds")
    options.add_network_options(p)


def run(args: argparse.Namespace) -> int:
    import json
    import logging
    from pathlib import Path

    if not 0 <= args.nice <= 19:
        from wary.controller.base.errors import InputError

        raise InputError(f"expected 0 to 19, got {args.nice}", field="--nice")
    from wary.controller.client.priority import lower_priority

    lower_priority(args.nice)  # before the imports and the threads that come with them

    from wary.controller.base.errors import InputError
    from wary.controller.view.node import ViewNode, ViewSettings
    from wary.controller.wire import keys

    arm, namespace = options.arm_from_args(args)
    if not 0 <= args.port <= 65535:
        raise InputError(f"expected a port from 0 to 65535, got {args.port}", field="--port")
    if args.model is not None and not (Path(args.model) / "skill.yaml").is_file():
        raise InputError("not a model directory (no skill.yaml)", file=args.model, field="--model")
    if args.obstacles_key is not None:
        try:
            keys.key(None, args.obstacles_key)
        except InputError as exc:
            raise InputError(exc.reason, field="--obstacles-key") from None
    settings = ViewSettings(arm=arm, namespace=namespace, host=args.host, port=args.port, model_dir=args.model,
                            mcap=args.mcap, **options.given(
                                obstacles_key=args.obstacles_key, rate=options.check_positive(args.rate, "--rate"),
                                trail_seconds=options.check_positive(args.trail, "--trail")))
    duration = options.duration_from_args(args)
    node = ViewNode(settings, connect=args.connect, listen=args.listen, config_file=args.config)
    host = "localhost" if args.host in ("127.0.0.1", "localhost", "::1") else args.host
    print(f"wary view: open Foxglove on ws://{host}:{node.port}"
          + (f"; recording to {node.mcap.partial} (renamed {node.mcap.path} at exit)" if node.mcap else ""),
          flush=True)
    final = None
    try:
        with on_stop_signals(node.stop):
            node.run(duration)
    finally:
        final = node.close()
        logging.getLogger("wary.view").info("%s", json.dumps(node.summary()))
    if final is not None:
        print(f"wary view: MCAP log {final}", flush=True)
    return 0
