"""Generate the shipped 3-D demonstrations (run from the repository root).

    python examples/spatial/generate.py     # rewrites examples/spatial/demos and examples/spatial/heldout

The task is a reach below the da Vinci's remote centre of motion, in ``PSM1_base`` (m): from
(-8, -6, -15) cm to (8, 7, -15) cm, rising 2.5 cm over its middle, in about 3.5 s
(``wary.sim.demonstrator.spatial_board``).
The seeded human-like demonstrator (``wary.sim.demonstrator``, the planar examples' person, here in
3-D) keeps about 4.5 cm from a cat's centre and 2.5 cm from a vase's, moving straight away from the
object across its path, with hand tremor, timing variation and trial-to-trial variation of the
clearance. Objects lie beside and below the path, never between it and the RCM, where the
instrument's shaft passes. Outputs:

* ``demos/``: 6 obstacle-free, 6 cat and 6 vase training demonstrations (frame ``PSM1_base``);
* ``demos/obstacle_classes/vase.yaml``: what this task's vase is, a label of the user's own (no
  built-in class has it): a cylinder 12 mm across, 2 cm tall, 2 mm safety margin;
* ``heldout/scenes/``: scenes the learner never saw (a cat, a vase, both, a new goal with a cat) and
  ``heldout/demos/`` the demonstrator's answer for each (same stem).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import yaml
from wary.controller.formats.demonstrations import write_demonstration
from wary.controller.formats.scene import ObstacleSpec
from wary.sim.demonstrator import Demonstrator, spatial_board, spatial_responses

ROOT = Path(__file__).resolve().parent
FRAME = "PSM1_base"

# (fraction of the path, (left, up) offset across it in m) for each training obstacle
TRAIN = {
    "cat": [(0.30, (0.006, -0.008)), (0.40, (-0.004, -0.006)), (0.50, (0.008, -0.010)), (0.60, (-0.003, -0.012)),
            (0.45, (-0.009, -0.004)), (0.55, (0.002, -0.010))],
    "vase": [(0.35, (-0.004, -0.006)), (0.50, (0.006, -0.003)), (0.65, (-0.007, -0.007)), (0.40, (0.002, -0.009)),
             (0.58, (-0.003, -0.005)), (0.30, (0.005, -0.007))],
}
NEW_GOAL = np.array([0.09, 0.03, -0.16])
HELDOUT = {
    "cat": ([("cat", 0.47, (-0.004, -0.007))], None),
    "vase": ([("vase", 0.62, (0.003, -0.006))], None),
    "cat_vase": ([("cat", 0.32, (0.006, -0.005)), ("vase", 0.70, (-0.003, -0.006))], None),
    "new_goal": ([("cat", 0.50, (0.005, -0.007))], NEW_GOAL),
}

VASE_CLASS = """\
# This task's vase: a label of the user's own (no built-in class has it), taught with a bare tool.
# wary learn takes its shape and margin from here (the demonstrations pass about 2.5 cm from its centre,
# outside its keep-out of 12-18 mm: 6 mm radius, or 10 mm half height, + 2 mm margin + the 4 mm tool tip)
# and copies them into the model. Written by examples/spatial/generate.py.
name: vase
plugin: gaussian
parameters:                    # replaced by the learned reward
  weight: 5.0
  covariance: [[0.0001, 0.0, 0.0], [0.0, 0.0001, 0.0], [0.0, 0.0, 0.0001]]   # (10 mm)^2
geometry:
  type: cylinder
  radius: 0.006                # m
  length: 0.020                # m, standing along z
safety_margin: 0.002           # m
"""


def _obstacles(demo: Demonstrator, items, goal=None):
    pos = [(name, demo.place(f, off, goal)) for name, f, off in items]
    specs = [ObstacleSpec.model_validate({"class": n, "position": [float(v) for v in p]}) for n, p in pos]
    return pos, specs


def main() -> None:
    for part in ("demos", "heldout"):
        shutil.rmtree(ROOT / part, ignore_errors=True)
    board = spatial_board()
    # the planar examples' pace (about 6 cm/s): a person at the console, and what the MPC's 0.6 s horizon sees
    demo = Demonstrator(board, spatial_responses(), duration=3.5, seed=11)
    train = ROOT / "demos"
    for i in range(6):
        t, x = demo.demonstrate([])
        write_demonstration(train, f"nominal_{i + 1:02d}", t, x, frame=FRAME)
    for name, places in TRAIN.items():
        for i, (f, off) in enumerate(places):
            pos, specs = _obstacles(demo, [(name, f, off)])
            t, x = demo.demonstrate(pos)
            write_demonstration(train, f"{name}_{i + 1:02d}", t, x, specs, frame=FRAME)
    (train / "obstacle_classes").mkdir()
    (train / "obstacle_classes" / "vase.yaml").write_text(VASE_CLASS)
    scenes = ROOT / "heldout" / "scenes"
    scenes.mkdir(parents=True)
    for stem, (items, goal) in HELDOUT.items():
        pos, specs = _obstacles(demo, items, goal)
        t, x = demo.demonstrate(pos, goal)
        write_demonstration(ROOT / "heldout" / "demos", stem, t, x, specs, frame=FRAME)
        scene = {
            "start": [float(v) for v in board.start],
            "goal": [float(v) for v in (board.goal if goal is None else goal)],
            "duration": round(float(t[-1]), 3),
            "frame": FRAME,
            "obstacles": [s.as_yaml() for s in specs],
        }
        (scenes / f"{stem}.yaml").write_text(yaml.safe_dump(scene, sort_keys=False, default_flow_style=None))
    print(f"wrote {len(list(train.glob('*.yaml')))} training and {len(HELDOUT)} held-out demonstrations to {ROOT}")


if __name__ == "__main__":
    main()
