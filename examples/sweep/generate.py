"""Generate the shipped demonstrations of the sweeping task (run from the repository root).

    python examples/sweep/generate.py      # rewrites examples/sweep/demos/ and examples/sweep/scene.yaml
    python examples/sweep/generate.py --motion --out DIR   # also the crumbs' recorded motion, two-crumb sweeps

The task (the last section of the paper): sweep with a small brush held by the da Vinci from P_I to a
dust pan 14 cm away; objects of class ``crumb`` (object A) must end in the pan, objects of class
``vase`` (object B) must never be touched. The seeded human-like demonstrator
(``wary.sim.demonstrator``, with the task's ``sweep_board()`` and ``sweep_responses()`` of
``wary.controller.tasks.sweep.demonstrator``) makes, with hand tremor,
timing variation and trial-to-trial variation of its response:

* 6 sweeps over an empty table (they teach the nominal skill);
* 6 sweeps with a vase at a different place near the stroke each time: the person keeps the brush's
  centre about 4 cm from the vase's axis (its farthest corner about 1 cm from its surface);
* 6 sweeps with a crumb at a different place near the stroke: the person brings the brush until the
  crumb is 5 mm from the brush's middle and pushes it on into the pan.

Each demonstration is the tool tip's path in the task plane (``frame: sweep``); the recorded obstacle
position is where the object stood when the sweep began. With ``--motion``, a crumb's demonstration
also records how the crumb moved (``motion:``, a CSV beside it): the tool's path is played on the
simulated arm in the simulator's world (brush, pan, the crumb's physics;
:func:`wary.controller.tasks.sweep.sim.replay.record_object_motion`) and the crumb's position is
sampled at 10 Hz, as ``scene/obstacles`` gives it while recording (the IOC's closed loop replays
it); and 2 sweeps with two crumbs each are added. Not the shipped set: learned from it, the sweep
measured worse (README, "The sweeping task"), so the shipped demonstrations are the first ones.
``scene.yaml`` is the task for the
simulator, ``wary plan`` and ``wary sweep``: start, tool goal, where the plane sits in ``PSM1_base``,
the brush, the pan, the loose objects' physics (``sweep:``, see ``wary.controller.tasks.sweep.scene``) and
one crumb and one vase at typical places (``wary sweep`` moves them for every trial).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import yaml
from wary.controller.formats.demonstrations import ObstacleMotion, write_demonstration
from wary.controller.formats.scene import ObstacleSpec, load_scene
from wary.controller.tasks.sweep.demonstrator import sweep_board, sweep_responses
from wary.sim.demonstrator import Demonstrator

ROOT = Path(__file__).resolve().parent
PLANE_ORIGIN = [-0.065, 0.0, -0.15]  # m: the stroke is centred under the RCM, 15 cm below it

# (fraction of the stroke, signed lateral offset in m) of each training object
TRAIN = {
    "vase": [(0.55, 0.016), (0.65, -0.020), (0.50, -0.012), (0.70, 0.024), (0.60, -0.026), (0.58, 0.010)],
    "crumb": [(0.28, 0.010), (0.35, -0.014), (0.22, -0.006), (0.40, 0.018), (0.30, -0.020), (0.38, 0.005)],
}
# two crumbs in one sweep: (fraction, offset) of each
TRAIN_PAIRS = [((0.24, 0.012), (0.45, -0.010)), ((0.30, -0.016), (0.48, 0.006))]
SCENE_OBJECTS = [("crumb", 0.30, 0.010), ("vase", 0.62, -0.018), ("crumb", 0.24, -0.012), ("crumb", 0.40, 0.016)]


def _spec(name: str, pos) -> ObstacleSpec:
    return ObstacleSpec.model_validate({"class": name, "position": [round(float(v), 5) for v in pos]})


def main(argv=None) -> None:
    import argparse

    from wary.controller.tasks.sweep.sim.replay import record_object_motion

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--motion", action="store_true",
                    help="record the crumbs' motion in the simulator and add the two-crumb sweeps")
    ap.add_argument("--out", type=Path, default=ROOT, help="folder for demos/ and scene.yaml (default: beside this)")
    args = ap.parse_args(argv)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    demos = out / "demos"
    if demos.exists():
        shutil.rmtree(demos)
    board = sweep_board()
    demo = Demonstrator(board, sweep_responses(), duration=4.0, seed=11)
    scene = {
        "start": [float(v) for v in board.start],
        "goal": [float(v) for v in board.goal],
        "duration": demo.duration,
        "frame": "sweep",
        "plane_origin": PLANE_ORIGIN,
        "obstacles": [_spec(n, demo.place(f, off)).as_yaml() for n, f, off in SCENE_OBJECTS],
        "sweep": {"table_below_plane": 0.020, "brush": {"depth": 0.010, "width": 0.030},
                  "pan": {"mouth": [0.13, 0.0], "depth": 0.05, "width": 0.06}},
    }
    header = "# The sweeping task (written by examples/sweep/generate.py; see controller/tasks/sweep/scene.py)\n"
    (out / "scene.yaml").write_text(header + yaml.safe_dump(scene, sort_keys=False, default_flow_style=None))
    world = load_scene(out / "scene.yaml")
    for i in range(6):
        t, x = demo.demonstrate([])
        write_demonstration(demos, f"nominal_{i + 1:02d}", t, x, frame="sweep")
    runs = [(name, f"{name}_{i + 1:02d}", [place]) for name, places in TRAIN.items() for i, place in enumerate(places)]
    if args.motion:
        runs += [("crumb", f"crumbs_{i + 1:02d}", list(pair)) for i, pair in enumerate(TRAIN_PAIRS)]
    for name, stem, places in runs:
        pos = [demo.place(f, off) for f, off in places]
        t, x = demo.demonstrate([(name, p) for p in pos])
        specs = [_spec(name, p) for p in pos]
        motions = ()
        if name == "crumb" and args.motion:
            tracks = record_object_motion(world, [(name, s.position) for s in specs], t, x)
            motions = [ObstacleMotion(tr[:, 0], tr[:, 1:]) for tr in tracks]
            ends = ", ".join(f"({1000 * tr[-1, 1]:.0f}, {1000 * tr[-1, 2]:.0f}) mm" for tr in tracks)
            print(f"{stem}: crumbs end at {ends}")
        write_demonstration(demos, stem, t, x, specs, frame="sweep", motions=motions)
    print(f"wrote {len(list(demos.glob('*.yaml')))} demonstrations to {demos} and {out / 'scene.yaml'}")


if __name__ == "__main__":
    main()
