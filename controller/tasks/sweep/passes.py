"""Where each sweep of a trial starts: one sweep (one goal, the pan) per crumb, from behind it.

A trial with several crumbs is swept the way a person with a brush would do it: the brush is lifted,
set down behind one crumb, on that crumb's straight line to the goal, and the controller is sent the
pan as its goal; the nominal skill, the crumbs' learned attraction and the vase's learned repulsion
shape the stroke from there. Then the next crumb still out of the pan, until every crumb is in or
the trial's passes are spent. The crumb taken first is the one nearest the goal: its stroke is the
shortest and leaves the crumbs behind it where they lie (a stroke that starts behind a far crumb
runs into the near ones from whatever side). The placement rule keeps the vase off every crumb's
line to the goal (:mod:`.trials`); a crumb the brush knocked aside may have a line that passes the
vase: its start is then kept away from the vase, but not its stroke.

A start is ``behind`` m behind the crumb's centre (the brush's V face then meets the crumb after a
short run-up), or farther in steps of ``step`` up to ``farthest`` when that one is too near another
crumb (the brush would land on it), the vase (inside its learned reach), outside the model's
workspace (``bounds``, less ``BOUNDS_MARGIN``: the controller refuses a tool outside it) or over the
dust pan's walls (``avoid``: their footprint grown by the brush's, :func:`tip_keepouts`: the brush
cannot be set down there). When no distance on the crumb's line is clear, the line is turned about
the crumb by ``ANGLES`` (the brush then meets the crumb off its middle, and the crumb's learned
attraction brings it round); every crumb's own line is tried before any turned one. Starts whose
straight stroke to the goal keeps ``stroke_clearance`` from every vase come first. A crumb with no
clear start is left for later; with none at all the pass starts at the task's start (P_I).

Pure numpy; positions are plane coordinates (m).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

BEHIND = 0.030  # m: the nearest start behind a crumb's centre
STEP = 0.010  # m between the starts tried
FARTHEST = 0.060  # m: the farthest start tried
CRUMB_CLEARANCE = 0.025  # m: a start's least distance to any other crumb's centre
VASE_CLEARANCE = 0.040  # m: a start's least distance to a vase's axis (the protective stop's ring is 32 mm)
STROKE_CLEARANCE = 0.025  # m: a preferred start's straight stroke to the goal passes every vase this far off
BOUNDS_MARGIN = 0.005  # m: a start stays this far inside the workspace box
ANGLES = np.radians([0.0, 20.0, -20.0, 40.0, -40.0])  # turns of a crumb's line tried, in this order


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    d = b - a
    u = 0.0 if float(d @ d) == 0.0 else float(np.clip((p - a) @ d / (d @ d), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + u * d)))


def tip_keepouts(walls: Sequence[tuple[np.ndarray, np.ndarray]],
                 brush: tuple[np.ndarray, np.ndarray]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Where the tool tip may not be set down: each wall box (lower (2,), upper (2,)) m grown by the brush's
    footprint about the tip (lower (2,), upper (2,)) m, so that the brush would overlap it."""
    lo_b, hi_b = (np.asarray(v, float) for v in brush)
    return [(np.asarray(a, float) - hi_b, np.asarray(b, float) - lo_b) for a, b in walls]


def pass_start(crumbs: Mapping[str, np.ndarray], vases: Sequence[np.ndarray], goal: np.ndarray,
               fallback: np.ndarray, *, behind: float = BEHIND, step: float = STEP, farthest: float = FARTHEST,
               crumb_clearance: float = CRUMB_CLEARANCE, vase_clearance: float = VASE_CLEARANCE,
               stroke_clearance: float = STROKE_CLEARANCE,
               bounds: tuple[np.ndarray, np.ndarray] | None = None,
               avoid: Sequence[tuple[np.ndarray, np.ndarray]] = ()) -> tuple[str | None, np.ndarray]:
    """The next sweep's crumb and start (2,) m; ``(None, fallback)`` when no crumb has a clear start.

    Parameters
    ----------
    crumbs: id -> (2,) m of each crumb still out of the pan. vases: (2,) m each. goal: the tool's goal (2,) m.
    fallback: where a pass starts without a clear crumb (the task's start), (2,) m.
    behind, step, farthest, crumb_clearance, vase_clearance, stroke_clearance: m (module docstring).
    bounds: the model's workspace box (lower (2,), upper (2,)) m; None: no bound.
    avoid: boxes (lower (2,), upper (2,)) m where no start may lie (the pan, grown by the brush).
    """
    goal = np.asarray(goal, float)
    if bounds is None:
        lo, hi = np.full(2, -np.inf), np.full(2, np.inf)
    else:
        lo, hi = np.asarray(bounds[0], float)[:2] + BOUNDS_MARGIN, np.asarray(bounds[1], float)[:2] - BOUNDS_MARGIN
    vases = [np.asarray(v, float) for v in vases]
    order = sorted(crumbs, key=lambda k: (float(np.linalg.norm(np.asarray(crumbs[k], float) - goal)), k))
    # every crumb's own line first (nearest crumb first), then the turned lines
    for angles in (ANGLES[:1], ANGLES[1:]):
        for cid in order:
            c = np.asarray(crumbs[cid], float)
            others = [np.asarray(o, float) for k, o in crumbs.items() if k != cid]
            away = c - goal
            norm = float(np.linalg.norm(away))
            if norm < 1e-9:
                continue
            clear = []
            for a in angles:
                u = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]) @ (away / norm)
                for d in np.arange(behind, farthest + 1e-9, step):
                    s = c + d * u
                    if np.all(s >= lo) and np.all(s <= hi) \
                            and not any(np.all(s >= a) and np.all(s <= b) for a, b in avoid) \
                            and all(np.linalg.norm(s - o) >= crumb_clearance for o in others) \
                            and all(np.linalg.norm(s - v) >= vase_clearance for v in vases):
                        clear.append(s)
            for s in clear:
                if all(_segment_distance(v, s, goal) >= stroke_clearance for v in vases):
                    return cid, s
            if clear:
                return cid, clear[0]
    return None, np.asarray(fallback, float)
