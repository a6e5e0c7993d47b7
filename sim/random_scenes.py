"""Random scenes on the demonstrator's board, and the demonstrator's answer to each (for tests and benchmarks).

A campaign of scenes like a new user's first trials: the demonstrator of :mod:`.demonstrator`
with three classes it treats differently (keep 45 mm from a cat's centre, 34 mm from a marker's,
18 mm from a sponge's: two built-in classes with their geometry and margins, and a label of the
user's own, a point to the collision check), its training demonstrations
(:func:`training_demonstrations`: 6 without obstacles and 6 per class), and seeded random scenes
(:func:`random_cases`):

* the goal moved from the board's by up to ``goal_shift`` (uniform over the disc);
* 1 to 3 obstacles of random classes, each within ``lateral`` of the intended (moved) centre line,
  between ``span[0]`` and ``span[1]`` of its length, at least ``min_gap`` apart (centre to
  centre: two objects cannot stand inside each other);
* in a fraction ``near_goal`` of the scenes one more obstacle close to the goal (``goal_ring``:
  from the inner to the outer distance, m), where its keep-out or its reach may claim the goal.

Each case carries the demonstrator's intended path for it (noise-free, its usual clearance) and
the clearance that path keeps from each obstacle: what a planner's path is compared with.
Positions m, times s; everything seeded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from wary.controller.formats.demonstrations import Demonstration
from wary.controller.formats.scene import ObstacleSpec, Scene
from wary.sim.demonstrator import Demonstrator, Response, paper_board

RESPONSES = {
    "cat": Response(clearance=0.045, reach=0.04),
    "marker": Response(clearance=0.034, reach=0.03),
    "sponge": Response(clearance=0.018, reach=0.02),
}
# (fraction of the path, signed lateral offset, m) of each class's training obstacles
TRAIN_PLACES = [(0.30, 0.010), (0.40, -0.012), (0.50, 0.015), (0.60, -0.008), (0.45, -0.018), (0.55, 0.007)]


def demonstrator(seed: int = 11) -> Demonstrator:
    """The campaign's demonstrator: the paper's board, the three classes of :data:`RESPONSES`."""
    return Demonstrator(paper_board(), dict(RESPONSES), seed=seed)


def training_demonstrations(seed: int = 11) -> list[Demonstration]:
    """6 obstacle-free demonstrations and 6 per class of :data:`RESPONSES`, each obstacle at another place."""
    dem = demonstrator(seed)
    out = [Demonstration(f"nominal_{i + 1:02d}", *dem.demonstrate([])) for i in range(6)]
    for name in RESPONSES:
        for i, (f, off) in enumerate(TRAIN_PLACES):
            pos = dem.place(f, off)
            spec = ObstacleSpec.model_validate({"class": name, "position": [float(v) for v in pos]})
            out.append(Demonstration(f"{name}_{i + 1:02d}", *dem.demonstrate([(name, pos)]), (spec,)))
    return out


@dataclass(frozen=True)
class SceneCase:
    """One random scene and the demonstrator's answer.

    Parameters
    ----------
    index: the case's number in its campaign. start, goal: (2,) m.
    classes: each obstacle's class. positions: (n, 2) m.
    near_goal: True when the last obstacle was placed close to the goal on purpose.
    path: (m, 2) the demonstrator's intended path for the scene, m.
    clearances: (n,) m, that path's closest approach to each obstacle's centre.
    """

    index: int
    start: np.ndarray
    goal: np.ndarray
    classes: tuple[str, ...]
    positions: np.ndarray
    near_goal: bool
    path: np.ndarray
    clearances: np.ndarray

    def scene(self, duration: float | None = None) -> Scene:
        """The case as a scene (``duration`` None: the model's demonstrated one)."""
        return Scene.model_validate({
            "start": [float(v) for v in self.start], "goal": [float(v) for v in self.goal], "duration": duration,
            "obstacles": [{"class": c, "position": [float(v) for v in p]}
                          for c, p in zip(self.classes, self.positions, strict=True)],
        })


def _disc(rng: np.random.Generator, radius: float) -> np.ndarray:
    r = radius * np.sqrt(rng.uniform())
    a = rng.uniform(-np.pi, np.pi)
    return r * np.array([np.cos(a), np.sin(a)])


def random_cases(n: int, *, seed: int = 1, goal_shift: float = 0.02, lateral: float = 0.02,
                 span: tuple[float, float] = (0.25, 0.75), max_obstacles: int = 3, min_gap: float = 0.03,
                 near_goal: float = 0.0, goal_ring: tuple[float, float] = (0.01, 0.06)) -> list[SceneCase]:
    """``n`` seeded cases (see the module docstring); the first k of a campaign do not depend on ``n``."""
    dem = demonstrator()
    board = dem.board
    names = list(RESPONSES)
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        goal = board.goal + _disc(rng, goal_shift)
        count = int(rng.integers(1, max_obstacles + 1))
        classes: list[str] = []
        positions: list[np.ndarray] = []
        while len(positions) < count:
            p = dem.place(rng.uniform(*span), rng.uniform(-lateral, lateral), goal)
            c = names[int(rng.integers(len(names)))]
            if all(np.linalg.norm(p - q) >= min_gap for q in positions):
                classes.append(c)
                positions.append(p)
        close = bool(rng.uniform() < near_goal)
        if close:
            while True:
                r = rng.uniform(*goal_ring)
                a = rng.uniform(-np.pi, np.pi)
                p = goal + r * np.array([np.cos(a), np.sin(a)])
                if all(np.linalg.norm(p - q) >= min_gap for q in positions):
                    break
            classes.append(names[int(rng.integers(len(names)))])
            positions.append(p)
        pos = np.array(positions)
        path = dem.path(list(zip(classes, pos, strict=True)), goal)
        clear = np.array([np.min(np.linalg.norm(path - p, axis=1)) for p in pos])
        out.append(SceneCase(k, board.start.copy(), goal, tuple(classes), pos, close, path, clear))
    return out
