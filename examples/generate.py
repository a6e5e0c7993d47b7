"""Generate the shipped demonstrations of the planar two-wall task (run from the repository root).

    python examples/generate.py            # rewrites examples/planar/

A seeded human-like demonstrator (``wary.sim.demonstrator``) follows the centre line of a board
between two walls from P_I to P_G, keeps about 4.5 cm from a cat and 2.5 cm from a chair (to their centres), with hand
tremor, timing variation and trial-to-trial variation of its clearance. Outputs:

* ``planar/demos/``: training demonstrations: 6 obstacle-free, 6 around a cat, 6 around a chair,
  each obstacle at a different place along the path.
* ``planar/heldout/scenes/``: scenes the learner never saw: a cat, a chair, a cat and a chair
  together, and a new goal P'_G with a cat; ``planar/heldout/demos/`` the demonstrator's answer
  for each (same stem), to compare the planned path against.
* ``planar/demos/obstacle_classes/chair.yaml``: what this task's chair is (a leg 2 cm across). The
  demonstrator keeps 2.5 cm from a chair's centre whatever its shape; next to the corners of the
  built-in chair (a 3 x 3 cm box) that is inside its keep-out (box + 3 mm margin + the 4 mm tool
  tip), and ``wary learn`` would refuse the demonstrations. The learned chair takes this class's
  geometry and margin instead (README, "Where classes come from").
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import yaml
from wary.controller.formats.demonstrations import write_demonstration
from wary.controller.formats.scene import ObstacleSpec
from wary.sim.demonstrator import Demonstrator, paper_board, paper_responses

ROOT = Path(__file__).resolve().parent / "planar"

# (fraction of the path, signed lateral offset in m) for each training obstacle
TRAIN = {
    "cat": [(0.30, 0.010), (0.40, -0.012), (0.50, 0.015), (0.60, -0.008), (0.45, -0.018), (0.55, 0.007)],
    "chair": [(0.35, -0.008), (0.50, 0.012), (0.65, -0.015), (0.40, 0.006), (0.58, -0.010), (0.30, 0.009)],
}
NEW_GOAL = np.array([0.24, 0.09])
HELDOUT = {
    "cat": ([("cat", 0.47, -0.010)], None),
    "chair": ([("chair", 0.62, 0.006)], None),
    "cat_chair": ([("cat", 0.32, 0.011), ("chair", 0.70, -0.006)], None),
    "new_goal": ([("cat", 0.50, 0.010)], NEW_GOAL),
}


def _obstacles(demo: Demonstrator, items, goal=None):
    pos = [(name, demo.place(f, off, goal)) for name, f, off in items]
    specs = [ObstacleSpec.model_validate({"class": n, "position": [float(v) for v in p]}) for n, p in pos]
    return pos, specs


CHAIR_CLASS = """\
# The planar examples' chair: a leg 2 cm across, which the demonstrator passes about 2.5 cm from
# (its centre). wary learn uses this class instead of the built-in chair (a 3 x 3 cm box, whose corners
# would put the demonstrations inside its keep-out) and copies its geometry and margin into the model.
# Written by examples/generate.py.
name: chair
plugin: gaussian
parameters:                    # replaced by the learned reward
  weight: 5.0
  covariance: [[0.000064, 0.0, 0.0], [0.0, 0.000064, 0.0], [0.0, 0.0, 0.000064]]   # (8 mm)^2
geometry:
  type: cylinder
  radius: 0.010                # m
  length: 0.040                # m, standing along z
safety_margin: 0.003           # m
"""


def main() -> None:
    if ROOT.exists():
        shutil.rmtree(ROOT)
    board = paper_board()
    demo = Demonstrator(board, paper_responses(), seed=7)
    walls = [[[float(a), float(b)] for a, b in w] for w in board.walls(24)]
    train = ROOT / "demos"
    for i in range(6):
        t, x = demo.demonstrate([])
        write_demonstration(train, f"nominal_{i + 1:02d}", t, x, frame="board")
    for name, places in TRAIN.items():
        for i, (f, off) in enumerate(places):
            pos, specs = _obstacles(demo, [(name, f, off)])
            t, x = demo.demonstrate(pos)
            write_demonstration(train, f"{name}_{i + 1:02d}", t, x, specs, frame="board")
    (train / "obstacle_classes").mkdir()
    (train / "obstacle_classes" / "chair.yaml").write_text(CHAIR_CLASS)
    scenes = ROOT / "heldout" / "scenes"
    scenes.mkdir(parents=True)
    for stem, (items, goal) in HELDOUT.items():
        pos, specs = _obstacles(demo, items, goal)
        t, x = demo.demonstrate(pos, goal)
        write_demonstration(ROOT / "heldout" / "demos", stem, t, x, specs, frame="board")
        scene = {
            "start": [float(v) for v in board.start],
            "goal": [float(v) for v in (board.goal if goal is None else goal)],
            "duration": round(float(t[-1]), 3),
            "obstacles": [s.as_yaml() for s in specs],
            "walls": walls if goal is None else [],
        }
        (scenes / f"{stem}.yaml").write_text(yaml.safe_dump(scene, sort_keys=False, default_flow_style=None))
    print(f"wrote {len(list(train.glob('*.yaml')))} training and {len(HELDOUT)} held-out demonstrations to {ROOT}")


if __name__ == "__main__":
    main()
