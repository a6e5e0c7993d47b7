"""``wary import BAG... -o DEMO_DIR``: rosbag2 recordings (``ros2 bag record``) -> demonstrations.

Reads every bag first (:func:`wary.controller.formats.bags.read_bag`), cuts each into one
demonstration per motion (:func:`~wary.controller.formats.bags.demonstrations_of`), and only when
every bag is good writes the demonstrations (YAML + CSV, each file atomically), named
``<bag>_<NN>``, then prints a table of them and of the motions left out. A bad bag is one line
naming the bag and the topic, exit status 2, and nothing written. (The module is not called
``import``: that is a Python keyword.)
"""

from __future__ import annotations

import argparse

from wary.controller.commands import options
from wary.controller.formats.motion_options import MotionOptions
from wary.controller.wire import keys

NAME = "import"
DEFAULT_OBSTACLES_TOPIC = "/" + keys.SCENE_OBSTACLES

# MotionOptions field (the option's dest) -> its flag; left-out options keep MotionOptions' defaults
FLAGS = {"rest_speed": "--rest-speed", "rest_time": "--rest-time", "min_length": "--min-length",
         "return_radius": "--return-radius", "keep_returns": "--keep-returns"}


def add_parser(sub) -> None:
    """Register ``wary import``."""
    d = MotionOptions
    p = options.add_command(sub, NAME, run, "turn rosbag2 recordings (ros2 bag record) into demonstrations", """
        Read one or more rosbag2 bags (sqlite3 or MCAP: a bag directory, or one .db3 or .mcap file) holding the
        tool's pose (/<arm>/measured_cp, geometry_msgs/PoseStamped) and optionally the obstacles
        (vision_msgs/Detection3DArray), and write one demonstration per motion (the time between two rests)
        into DEMO_DIR, named after the bag and the motion's index. Returns of the tool to where the previous
        demonstration started are skipped. Nothing is written unless every bag reads.
        """)
    p.add_argument("bags", nargs="+", metavar="BAG", help="a bag directory, or a .db3 or .mcap file")
    p.add_argument("-o", "--output", required=True, metavar="DEMO_DIR", help="directory of demonstrations")
    p.add_argument("--arm", default=keys.DEFAULT_ARM,
                   help=f"arm name: the pose topic is /<arm>/measured_cp and the frame <arm>_base "
                        f"(default {keys.DEFAULT_ARM})")
    p.add_argument("--topic", help="the pose topic (default /<arm>/measured_cp)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--obstacles-topic", metavar="TOPIC",
                       help=f"the obstacles topic (default {DEFAULT_OBSTACLES_TOPIC}, if the bag has it; "
                            "given explicitly, every bag must have it)")
    where.add_argument("--scene", metavar="FILE",
                       help="the same obstacles (a scene YAML's) for every demonstration, instead of a topic")
    p.add_argument("--frame", help="the frame_id every message must have (default <arm>_base)")
    p.add_argument("--rest-speed", type=float, metavar="M/S",
                   help=f"the tool rests while slower than this, m/s (default {d.rest_speed:g})")
    p.add_argument("--rest-time", type=float, metavar="S",
                   help=f"a rest lasts at least this long, s (default {d.rest_time:g})")
    p.add_argument("--min-length", type=float, metavar="M",
                   help=f"motions with a shorter path are dropped, m (default {d.min_length:g})")
    p.add_argument("--return-radius", type=float, metavar="M",
                   help=f"a motion ending this close to where the previous kept one started is a return, "
                        f"skipped, m (default {d.return_radius:g})")
    p.add_argument("--keep-returns", action="store_true", default=None, help="keep the returns as demonstrations")
    p.add_argument("--rate", type=float, default=100.0, metavar="HZ",
                   help="keep at most this many samples per second (default 100; 0 keeps all)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace demonstrations of the same name in DEMO_DIR (default: refuse)")


def _mm(v: float) -> str:
    return f"{1000 * v:.0f} mm"


def _obstacles_text(obstacles) -> str:
    if not obstacles:
        return "none"
    return ", ".join(f"{o.class_name} ({', '.join(f'{1000 * v:.0f}' for v in o.position)}) mm" for o in obstacles)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    import numpy as np
    from wary.controller.base.errors import InputError
    from wary.controller.formats.bags import demonstrations_of, read_bag
    from wary.controller.formats.demonstrations import write_demonstration
    from wary.controller.formats.plane import plane_origin_of, to_base
    from wary.controller.formats.scene import ObstacleSpec, load_scene

    out_dir = Path(args.output)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError("expected a directory", file=out_dir, field="-o")
    if not args.rate >= 0:
        raise InputError(f"expected a rate >= 0, got {args.rate:g}", field="--rate")
    try:
        keys.key(args.arm, keys.MEASURED_CP)
    except InputError as exc:
        raise InputError(exc.reason, field="--arm") from None
    segmentation = options.from_args(MotionOptions, args, FLAGS)
    pose_topic = args.topic or f"/{args.arm}/{keys.MEASURED_CP}"
    frame = args.frame or f"{args.arm}_base"
    scene_obstacles = None
    if args.scene:
        scene = load_scene(args.scene)
        origin = plane_origin_of(scene)
        scene_obstacles = [
            ObstacleSpec(**{"class": o.class_name, "size": o.size,
                            "position": tuple(float(v) for v in to_base(np.array(o.position), origin)[0])})
            for o in scene.obstacles]
    obstacles_topic = None if args.scene else (args.obstacles_topic or DEFAULT_OBSTACLES_TOPIC)
    demos, left_out, recs = [], [], []
    for bag in args.bags:
        rec = read_bag(bag, pose_topic, obstacles_topic, frame=frame,
                       obstacles_required=args.obstacles_topic is not None)
        kept, motions = demonstrations_of(rec, segmentation, rate=args.rate or None, obstacles=scene_obstacles)
        recs.append(rec)
        demos += [(rec, d) for d in kept]
        left_out += [(rec, m) for m in motions if m.verdict != "kept"]
    if not demos:
        raise InputError("no motion long enough to be a demonstration in "
                         f"{', '.join(args.bags)} (see --rest-speed, --rest-time, --min-length)", field="BAG")
    names = [d.name for _, d in demos]
    clash = sorted({n for n in names if names.count(n) > 1})
    if clash:
        raise InputError(f"two bags give the same demonstration names ({', '.join(clash)}): rename one bag",
                         field="BAG")
    if not args.overwrite:
        existing = [n for n in names if (out_dir / f"{n}.yaml").exists() or (out_dir / f"{n}.csv").exists()]
        if existing:
            raise InputError(f"{existing[0]}.yaml already exists ({len(existing)} of the {len(names)} names); "
                             "choose another -o, or --overwrite", file=out_dir, field="-o")
    for rec, d in demos:
        write_demonstration(out_dir, d.name, d.t, d.x, d.obstacles, frame=rec.frame)
    print(f"{'demonstration':24s} {'start':>8s} {'duration':>9s} {'length':>8s}  obstacles")
    for _, d in demos:
        print(f"{d.name:24s} {d.start:7.2f}s {d.motion.duration:8.2f}s {_mm(d.motion.length):>8s}  "
              f"{_obstacles_text(d.obstacles)}")
    for rec, m in left_out:
        why = ("shorter than --min-length" if m.verdict == "short"
               else "a return to where the previous demonstration started (--keep-returns keeps it)")
        print(f"  left out: {rec.name} at {m.start - float(rec.t[0]):.2f} s, {m.duration:.2f} s, "
              f"{_mm(m.length)}: {why}")
    skipped = sum(rec.skipped for rec in recs)
    tail = f"; {skipped} poses skipped (stamp not after the previous one)" if skipped else ""
    print(f"wrote {len(demos)} demonstrations to {out_dir}{tail}")
    return 0
