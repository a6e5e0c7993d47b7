"""``wary record``: record ``measured_cp`` (simulator or real arm) into a demonstration.

Subscribes to ``<arm>/measured_cp`` and ``scene/obstacles``, records until ``--duration`` or
Ctrl-C (SIGINT/SIGTERM end the recording, they do not abort it), then writes ``NAME.csv`` and
``NAME.yaml`` atomically (:func:`wary.controller.client.recorder.record_demonstration`): an
interruption leaves either the whole demonstration or none. ``--dims 2`` projects onto the scene
plane (``--plane-origin``, else the ``--scene``'s ``plane_origin``, else the default); ``--dims 3``
keeps ``PSM1_base`` coordinates.
"""

from __future__ import annotations

import argparse
import re

from wary.controller.commands import options
from wary.controller.commands.stop_signals import on_stop_signals

_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.\-]*$")


def add_parser(sub) -> None:
    """Register ``wary record``."""
    summary = "record measured_cp from the simulator or a real arm into a demonstration"
    p = options.add_command(sub, "record", run, summary, """
        Record the tool-tip position (<arm>/measured_cp) and the obstacles (scene/obstacles) into a
        demonstration NAME.yaml + NAME.csv in DEMO_DIR, until --duration or Ctrl-C. Still samples at the start
        and the end are trimmed unless --no-trim.
        """)
    p.add_argument("-o", "--output", required=True, metavar="DEMO_DIR", help="directory of demonstrations")
    options.add_duration_option(p, "stop after S seconds (default: at Ctrl-C)")
    p.add_argument("--name", help="demonstration name (default: the next free demo_NNN)")
    options.add_arm_options(p)
    p.add_argument("--dims", type=int, choices=(2, 3), help="2: project onto the scene plane; 3 (default)")
    p.add_argument("--scene", metavar="FILE", help="scene YAML: its dimension and plane_origin are the defaults")
    options.add_plane_origin_option(p, "the 2-D plane's", from_scene=True)
    p.add_argument("--rate", type=float, default=100.0, metavar="HZ",
                   help="keep at most this many samples per second (default 100; 0 keeps all)")
    p.add_argument("--no-trim", action="store_true", help="keep the still head and tail")
    p.add_argument("--wait", type=float, default=5.0, metavar="S",
                   help="fail if no measured_cp arrives within S seconds (default 5)")
    options.add_network_options(p)


def run(args: argparse.Namespace) -> int:
    """Record one demonstration; returns 0 once it is written."""
    import logging
    import threading
    from pathlib import Path

    from wary.controller.base.errors import InputError
    from wary.controller.client.recorder import next_free_name, record_demonstration
    from wary.controller.formats.plane import plane_origin_of
    from wary.controller.formats.scene import load_scene

    out_dir = Path(args.output)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError("expected a directory", file=out_dir, field="-o")
    duration = options.duration_from_args(args)
    if not args.rate >= 0:
        raise InputError(f"expected a rate >= 0, got {args.rate:g}", field="--rate")
    wait = options.check_positive(args.wait, "--wait", " of seconds")
    arm, namespace = options.arm_from_args(args)
    name = args.name or next_free_name(out_dir)
    if not _NAME.match(name):
        raise InputError(f"{name!r} is not a usable file name (letters, digits, '_', '-', '.')", field="--name")
    if (out_dir / f"{name}.yaml").exists():
        raise InputError(f"{name}.yaml already exists; choose another --name", file=out_dir, field="--name")
    scene = load_scene(args.scene) if args.scene else None
    plane = plane_origin_of(scene, options.plane_origin_from_args(args))
    stop = threading.Event()

    def request_stop() -> None:
        if stop.is_set():
            logging.getLogger("wary.record").warning("already stopping: writing the demonstration")
        stop.set()

    # SIGINT/SIGTERM stay on the "finish up" handler while writing, so a second Ctrl-C cannot cut it
    with on_stop_signals(request_stop):
        path = record_demonstration(
            out_dir, name, connect=args.connect, listen=args.listen, config_file=args.config, arm=arm,
            namespace=namespace, wait=wait, duration=duration, stop=stop,
            dims=args.dims or (scene.dim if scene is not None else 3), plane_origin=plane,
            rate=args.rate or None, trim=not args.no_trim)
    print(path)
    return 0
