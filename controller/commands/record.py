"""``wary record``: record ``measured_cp`` (simulator or real arm) into a demonstration.

Subscribes to ``<arm>/measured_cp`` and ``scene/obstacles``, records until ``--duration`` or
Ctrl-C (SIGINT/SIGTERM end the recording, they do not abort it), then writes ``NAME.csv`` and
``NAME.yaml`` atomically with ``write_demonstration``: an interruption leaves either the whole
demonstration or none. ``--dims 2`` projects onto the scene plane (``--plane-origin``, else the
``--scene``'s ``plane_origin``, else the default); ``--dims 3`` keeps ``PSM1_base`` coordinates.
"""

from __future__ import annotations

import argparse
import logging
import re
import threading
import time
from pathlib import Path

from wary.controller.commands.stop_signals import on_stop_signals
from wary.controller.wire.session import add_network_arguments

log = logging.getLogger("wary.record")

_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.\-]*$")


def add_parser(subparsers) -> None:
    """Register ``wary record``."""
    p = subparsers.add_parser(
        "record",
        help="record measured_cp from the simulator or a real arm into a demonstration",
        description=(
            "Record the tool-tip position (<arm>/measured_cp) and the obstacles "
            "(scene/obstacles) into a demonstration NAME.yaml + NAME.csv in DEMO_DIR, until "
            "--duration or Ctrl-C. Still samples at the start and the end are trimmed unless "
            "--no-trim."
        ),
    )
    p.add_argument(
        "-o", "--output", required=True, metavar="DEMO_DIR", help="directory of demonstrations"
    )
    p.add_argument(
        "--duration", type=float, metavar="S", help="stop after S seconds (default: at Ctrl-C)"
    )
    p.add_argument("--name", help="demonstration name (default: the next free demo_NNN)")
    p.add_argument("--arm", default="PSM1", help="arm name (default PSM1)")
    p.add_argument("--namespace", help="key prefix of a bridge started with --namespace")
    p.add_argument(
        "--dims", type=int, choices=(2, 3), help="2: project onto the scene plane; 3 (default)"
    )
    p.add_argument(
        "--scene",
        metavar="FILE",
        help="scene YAML: its dimension and plane_origin are the defaults",
    )
    p.add_argument(
        "--plane-origin",
        type=float,
        nargs=3,
        metavar=("X", "Y", "Z"),
        help="origin of the 2-D plane in <arm>_base, m "
        "(default: the scene's, else -0.05 -0.05 -0.15)",
    )
    p.add_argument(
        "--rate",
        type=float,
        default=100.0,
        metavar="HZ",
        help="keep at most this many samples per second (default 100; 0 keeps all)",
    )
    p.add_argument("--no-trim", action="store_true", help="keep the still head and tail")
    p.add_argument(
        "--wait",
        type=float,
        default=5.0,
        metavar="S",
        help="fail if no measured_cp arrives within S seconds (default 5)",
    )
    add_network_arguments(p)
    p.set_defaults(func=run)


def next_free_name(directory: Path, prefix: str = "demo_") -> str:
    """The first ``demo_NNN`` with no ``.yaml`` or ``.csv`` in ``directory``."""
    i = 1
    while (directory / f"{prefix}{i:03d}.yaml").exists() or (
        directory / f"{prefix}{i:03d}.csv"
    ).exists():
        i += 1
    return f"{prefix}{i:03d}"


def run(args: argparse.Namespace) -> int:
    """Record one demonstration; returns 0 once it is written."""
    import numpy as np
    from wary.controller.base.errors import InputError
    from wary.controller.formats.demonstrations import write_demonstration
    from wary.controller.formats.plane import plane_origin_of
    from wary.controller.formats.recording import Recording
    from wary.controller.formats.scene import load_scene
    from wary.controller.wire import codec, keys
    from wary.controller.wire.counters import Counters
    from wary.controller.wire.errors import DecodeError
    from wary.controller.wire.session import open_session

    out_dir = Path(args.output)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError("expected a directory", file=out_dir, field="-o")
    if args.duration is not None and not args.duration > 0:
        raise InputError(
            f"expected a positive number of seconds, got {args.duration}", field="--duration"
        )
    if args.rate < 0:
        raise InputError(f"expected a rate >= 0, got {args.rate}", field="--rate")
    name = args.name or next_free_name(out_dir)
    if not _NAME.match(name):
        raise InputError(
            f"{name!r} is not a usable file name (letters, digits, '_', '-', '.')", field="--name"
        )
    if (out_dir / f"{name}.yaml").exists():
        raise InputError(
            f"{name}.yaml already exists; choose another --name", file=out_dir, field="--name"
        )
    scene = load_scene(args.scene) if args.scene else None
    dims = args.dims or (scene.dim if scene is not None else 3)
    plane = plane_origin_of(scene, args.plane_origin)
    cp_key = keys.key(args.arm, keys.MEASURED_CP, namespace=args.namespace)
    obstacles_key = keys.key(None, keys.SCENE_OBSTACLES, namespace=args.namespace)

    rec = Recording()
    dropped = Counters(("measured_cp", "scene/obstacles"))
    first = threading.Event()

    def on_pose(sample) -> None:
        try:
            msg = codec.decode_pose_stamped(sample.payload.to_bytes())
        except DecodeError:
            dropped.bump("measured_cp")
            return
        if rec.add_pose(msg.stamp, np.asarray(msg.position), msg.frame_id):
            first.set()

    def on_obstacles(sample) -> None:
        try:
            rec.set_detections(codec.decode_detections(sample.payload.to_bytes()))
        except DecodeError:
            dropped.bump("scene/obstacles")

    stop = threading.Event()

    def _stop() -> None:
        if stop.is_set():
            log.warning("already stopping: writing the demonstration")
        stop.set()

    # SIGINT/SIGTERM stay on the "finish up" handler while writing, so a second Ctrl-C cannot cut it
    with on_stop_signals(_stop):
        session = open_session(args.connect, args.listen, args.config)
        try:
            subs = [
                session.declare_subscriber(cp_key, on_pose),
                session.declare_subscriber(obstacles_key, on_obstacles),
            ]
            t_wait = time.monotonic()
            while not first.is_set():
                if stop.is_set():
                    raise InputError(
                        f"interrupted before any measured_cp arrived on {cp_key}", field="measured_cp"
                    )
                if time.monotonic() - t_wait > args.wait:
                    raise InputError(
                        f"no measured_cp arrived on {cp_key} within {args.wait:g} s: is the arm "
                        "(wary sim, or "
                        "zenoh-bridge-ros2dds in front of a dVRK) running and reachable?",
                        field="measured_cp",
                    )
                time.sleep(0.02)
            log.info(
                "recording %s into %s (%s)",
                cp_key,
                out_dir / name,
                f"{args.duration:g} s" if args.duration else "Ctrl-C to stop",
            )
            t_start = time.monotonic()
            next_report = t_start + 1.0
            while not stop.is_set():
                now = time.monotonic()
                if args.duration is not None and now - t_start >= args.duration:
                    break
                if now >= next_report:
                    log.info("recording: %.1f s, %d samples", rec.duration, len(rec))
                    next_report = now + 1.0
                time.sleep(0.02)
            for sub in subs:
                sub.undeclare()
        finally:
            session.close()
        demo = rec.demonstration(
            dims=dims, plane_origin=plane, rate=args.rate or None, trim=not args.no_trim
        )
        if rec.obstacle_changes:
            log.warning(
                "scene/obstacles changed %d times while recording; the last one is written",
                rec.obstacle_changes,
            )
        path = write_demonstration(out_dir, name, demo.t, demo.x, demo.obstacles, demo.frame)
    log.info(
        "wrote %s: %d samples over %.2f s, %d obstacles, %d-D (dropped %s, skipped %d)",
        path,
        len(demo.t),
        float(demo.t[-1]),
        len(demo.obstacles),
        dims,
        dropped.snapshot(),
        rec.skipped,
    )
    print(path)
    return 0
