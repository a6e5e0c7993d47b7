"""Where each sweep of a trial starts: one sweep (one goal, the pan) per crumb, from behind it.

A trial with several crumbs is swept the way a person with a brush would do it: the brush is lifted,
set down behind one crumb, on that crumb's straight line to the goal, and the controller is sent the
pan as its goal; the nominal skill, the crumbs' learned attraction and the vase's learned repulsion
shape the stroke from there. Then the next crumb still out of the pan, until every crumb is in or
the trial's passes are spent. The crumb taken first is the one nearest the goal: its stroke is the
shortest and leaves the crumbs behind it where they lie (a stroke that starts behind a far crumb
runs into the near ones from whatever side). The placement rule keeps the vase off every crumb's
line to the goal and off its run-up (the first start, ``BEHIND``; :mod:`.trials`); a crumb the brush
knocked aside may have a line that passes the vase: its start is then kept away from the vase, but
not its stroke.

A start is ``behind`` m behind the crumb's centre (the brush's V face then meets the crumb after a
short run-up), or farther in steps of ``step`` up to ``farthest`` when that one is too near another
crumb (the brush would land on it), the vase (inside its learned reach), outside the model's
workspace (``bounds``, less ``BOUNDS_MARGIN``: the controller refuses a tool outside it) or over the
dust pan's walls (``avoid``: their footprint grown by the brush's, :func:`tip_keepouts`: the brush
cannot be set down there). When no distance on the crumb's line is clear, the line is turned about
the crumb by ``ANGLES`` (the brush then meets the crumb off its middle, and the crumb's learned
attraction brings it round), the turn whose run-up is nearest the brush's +x first.

Which way is taken depends on two things, in this order of tiers (within a tier: the crumbs' own
lines, nearest crumb first, before turned lines):

1. *square and clean*: the run-up (start to crumb) is at most ``square_heading`` off +x, and the
   run-up and the stroke (crumb to goal) pass every other crumb ``sweep_clearance`` off;
2. *square, gathering*: as 1, but other crumbs may lie within ``gather_width`` of the way: in the
   V's middle, where they are carried along with this one;
3. *clean and steeper*, up to ``max_heading``;
4. any way up to ``max_heading``, even one whose brush edge knocks another crumb sideways.

Every tier passes every vase ``stroke_clearance`` off: a way that runs at a vase pushes crumbs into
it (in the first 100-trial run through the stack, 3 trials touched the vase so). A crumb with no
such way is left for later; with none at all, ``(None, fallback)``: the trial makes no more passes.

*Why the heading.* The brush's long side stays along y, so a push at heading ``h`` off +x meets the
crumb with one half of its V. Up to the V's half angle (``square_heading``, the runner passes the
brush's ``v_angle``, 30 degrees) the crumb is held between both halves; steeper, it rides on one face
as long as friction holds it (``max_heading``,
:func:`wary.controller.tasks.sweep.scene.carry_heading`, 49 degrees for the shipped brush and
crumb); steeper still, it slides off the face's end, sideways. Measured through the stack (seed 0,
100 trials, 180 of 200 crumbs in, the passes of the session before this rule): a crumb's first pass
put it in the pan with that one pass 98 times of 103 when its run-up was at most 30 degrees off x,
43 of 70 when steeper (13/17 at 30-40 degrees, 16/24 at 40-50, 14/29 beyond); of the first passes
whose way carried another crumb within 8 mm, 8 of 9 trials ended with every crumb in.
*Why clean.* A crumb the brush's edge meets (between ``gather_width`` and ``sweep_clearance`` off
its way) is knocked sideways, often next to the vase, where no later pass gets it: in the first
100-trial run 15 of 93 crumbs in three-crumb trials were lost so, against 3 of 76 in two-crumb trials.

A pass's goal is the pan, unless a vase stands on the crumb's straight line to it (the placement
rule keeps it off at the start of a trial, but a crumb knocked aside, or a placement of the
``demonstrated`` rule, may have one there): the pass then pushes the crumb to a via point beside the
vase (:func:`via_point`) and a later pass takes it from there to the pan, on a line clear of the
vase, so that the brush enters the pan's mouth square instead of coming round the vase onto a
side wall (:func:`next_pass`).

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
SWEEP_CLEARANCE = 0.022  # m: a clean way passes other crumbs this far off (brush's half width + crumb's half diagonal)
BOUNDS_MARGIN = 0.005  # m: a start stays this far inside the workspace box
ANGLES = np.radians([0.0, 10.0, -10.0, 20.0, -20.0, 30.0, -30.0, 40.0, -40.0])  # turns of a crumb's line tried
GATHER_WIDTH = 0.008  # m: a crumb this near the brush's way is inside the V face's span (half width - half diagonal)
VIA_OFFSETS = tuple(np.arange(0.035, 0.0651, 0.005))  # m: a via point's distances from the blocking vase's axis
VIA_SHIFTS = tuple(np.arange(-0.02, 0.0201, 0.005))  # m: and its shifts along the crumb's line (via_point)


def segment_distance_2d(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance (m) from point ``p`` (2,) to the segment from ``a`` (2,) to ``b`` (2,)."""
    d = b - a
    u = 0.0 if float(d @ d) == 0.0 else float(np.clip((p - a) @ d / (d @ d), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + u * d)))


def tip_keepouts(walls: Sequence[tuple[np.ndarray, np.ndarray]],
                 brush: tuple[np.ndarray, np.ndarray]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Where the tool tip may not be set down: each wall box (lower (2,), upper (2,)) m grown by the brush's
    footprint about the tip (lower (2,), upper (2,)) m, so that the brush would overlap it."""
    lo_b, hi_b = (np.asarray(v, float) for v in brush)
    return [(np.asarray(a, float) - hi_b, np.asarray(b, float) - lo_b) for a, b in walls]


def _box(bounds: tuple[np.ndarray, np.ndarray] | None) -> tuple[np.ndarray, np.ndarray]:
    if bounds is None:
        return np.full(2, -np.inf), np.full(2, np.inf)
    return np.asarray(bounds[0], float)[:2] + BOUNDS_MARGIN, np.asarray(bounds[1], float)[:2] - BOUNDS_MARGIN


def _heading(a: np.ndarray, b: np.ndarray) -> float:
    """How far (rad) the way from ``a`` (2,) to ``b`` (2,) m turns off +x, either side."""
    d = np.asarray(b, float) - np.asarray(a, float)
    return abs(float(np.arctan2(d[1], d[0])))


def via_point(crumb: np.ndarray, vases: Sequence[np.ndarray], goal: np.ndarray, *,
              stroke_clearance: float = STROKE_CLEARANCE, offsets: Sequence[float] = VIA_OFFSETS,
              shifts: Sequence[float] = VIA_SHIFTS, bounds: tuple[np.ndarray, np.ndarray] | None = None,
              avoid: Sequence[tuple[np.ndarray, np.ndarray]] = (),
              max_heading: float | None = None) -> np.ndarray | None:
    """Where to push a crumb first (2,) m when a vase stands on its straight line to the goal; None if none does.

    A vase within ``stroke_clearance`` of the segment from the crumb to the goal would make the brush
    carry the crumb round it, off the pan's centre line, onto a side wall of the pan (the first
    sessions' trial 32). The via point is beside that vase, ``offsets`` m from its axis across the
    line, on either side, moved by ``shifts`` m along it; kept are points inside ``bounds`` and outside
    ``avoid`` from which both legs (crumb to via point, via point to goal) pass every vase
    ``stroke_clearance`` off and run at most ``max_heading`` off +x. Of those, the one whose steeper
    leg is least steep is taken, the shorter way between equals: the brush's long side stays along y,
    so a steep leg loses the crumb off the V's end, and a steep last leg enters the pan's mouth at a
    slant, onto a side wall (trial 32's via point 45 mm beside the vase, the shortest way, left a last
    leg 51 degrees off x: its crumb went in 1 time of 5 through the stack; this rule's, (91, 45) mm,
    legs 38 and 42 degrees, went in 0 times of 3: a last leg steeper than the V's half angle still
    lands the brush on the side wall). None as well when no via point is clear (the pass then goes
    for the goal).

    Parameters
    ----------
    crumb: (2,) m. vases: (2,) m each. goal: (2,) m. stroke_clearance: m. offsets, shifts: m.
    bounds, avoid, max_heading: as :func:`pass_start`.
    """
    c, goal = np.asarray(crumb, float), np.asarray(goal, float)
    vases = [np.asarray(v, float) for v in vases]
    line = goal - c
    if float(np.linalg.norm(line)) < 1e-9:
        return None
    blocking = [v for v in vases if segment_distance_2d(v, c, goal) < stroke_clearance]
    if not blocking:
        return None
    along = line / float(np.linalg.norm(line))
    across = np.array([-along[1], along[0]])
    lo, hi = _box(bounds)
    best, best_key = None, (np.inf, np.inf)
    for v in blocking:
        for side in (1.0, -1.0):
            for r in offsets:
                for t in shifts:
                    w = v + side * r * across + t * along
                    if np.any(w < lo) or np.any(w > hi) or any(np.all(w >= a) and np.all(w <= b) for a, b in avoid):
                        continue
                    steep = max(_heading(c, w), _heading(w, goal))
                    if max_heading is not None and steep > max_heading:
                        continue
                    if all(segment_distance_2d(u, c, w) >= stroke_clearance and segment_distance_2d(u, w, goal)
                           >= stroke_clearance for u in vases):
                        key = (round(float(np.degrees(steep))), float(np.linalg.norm(w - c) + np.linalg.norm(goal - w)))
                        if key < best_key:
                            best, best_key = w, key
    return best


def pass_start(crumbs: Mapping[str, np.ndarray], vases: Sequence[np.ndarray], goal: np.ndarray,
               fallback: np.ndarray, *, behind: float = BEHIND, step: float = STEP, farthest: float = FARTHEST,
               crumb_clearance: float = CRUMB_CLEARANCE, vase_clearance: float = VASE_CLEARANCE,
               stroke_clearance: float = STROKE_CLEARANCE, sweep_clearance: float = SWEEP_CLEARANCE,
               bounds: tuple[np.ndarray, np.ndarray] | None = None,
               avoid: Sequence[tuple[np.ndarray, np.ndarray]] = (),
               goals: Mapping[str, np.ndarray] | None = None,
               max_heading: float | None = None, square_heading: float | None = None,
               gather_width: float = GATHER_WIDTH) -> tuple[str | None, np.ndarray]:
    """The next sweep's crumb and start (2,) m; ``(None, fallback)`` when no crumb has a clear start.

    Parameters
    ----------
    crumbs: id -> (2,) m of each crumb still out of the pan. vases: (2,) m each. goal: the tool's goal (2,) m.
    fallback: where a pass starts without a clear crumb (the task's start), (2,) m.
    behind, step, farthest, crumb_clearance, vase_clearance, stroke_clearance, sweep_clearance: m (module
        docstring).
    bounds: the model's workspace box (lower (2,), upper (2,)) m; None: no bound.
    avoid: boxes (lower (2,), upper (2,)) m where no start may lie (the pan, grown by the brush).
    goals: id -> the goal (2,) m of that crumb's pass when it is not ``goal`` (a :func:`via_point`); the
        crumb's line and stroke run to it. The crumbs are still taken nearest ``goal`` first.
    max_heading: rad; no run-up steeper than this off +x (the brush's V loses a crumb pushed steeper:
        :func:`wary.controller.tasks.sweep.scene.carry_heading`); None: any.
    square_heading: rad; run-ups up to this steep (the V's half angle: the crumb is held between both
        halves) come before steeper ones (module docstring); None: ``max_heading``.
    gather_width: m; another crumb this near the brush's way is carried along in the V's middle, not knocked.
    """
    goal = np.asarray(goal, float)
    lo, hi = _box(bounds)
    vases = [np.asarray(v, float) for v in vases]
    order = sorted(crumbs, key=lambda k: (float(np.linalg.norm(np.asarray(crumbs[k], float) - goal)), k))

    def target(cid: str) -> np.ndarray:
        return np.asarray(goals[cid], float) if goals is not None and cid in goals else goal

    def starts(cid: str, angles: np.ndarray) -> list[tuple[np.ndarray, float]]:
        c, to = np.asarray(crumbs[cid], float), target(cid)
        others = [np.asarray(o, float) for k, o in crumbs.items() if k != cid]
        away = c - to
        norm = float(np.linalg.norm(away))
        if norm < 1e-9:
            return []
        clear = []
        turns = [np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]) @ (away / norm) for a in angles]
        # the run-up (start to crumb, along -u) nearest the brush's +x first; none steeper than max_heading
        heading = [abs(float(np.arctan2(-u[1], -u[0]))) for u in turns]
        for h, u in sorted(zip(heading, turns, strict=True), key=lambda hu: hu[0]):
            if max_heading is not None and h > max_heading + 1e-12:
                continue
            for d in np.arange(behind, farthest + 1e-9, step):
                s = c + d * u
                if np.all(s >= lo) and np.all(s <= hi) \
                        and not any(np.all(s >= a) and np.all(s <= b) for a, b in avoid) \
                        and all(np.linalg.norm(s - o) >= crumb_clearance for o in others) \
                        and all(np.linalg.norm(s - v) >= vase_clearance for v in vases):
                    clear.append((s, h))
        return clear

    def legs(cid: str, s: np.ndarray) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
        c = np.asarray(crumbs[cid], float)
        return (s, c), (c, target(cid))  # the brush's way: run-up, then stroke

    def off_vases(cid: str, s: np.ndarray) -> bool:
        return all(segment_distance_2d(v, a, b) >= stroke_clearance for v in vases for a, b in legs(cid, s))

    def off_crumbs(cid: str, s: np.ndarray) -> bool:
        # the brush's edge would knock another crumb sideways, off anything a later pass can do
        return all(segment_distance_2d(np.asarray(o, float), a, b) >= sweep_clearance
                   for k, o in crumbs.items() if k != cid for a, b in legs(cid, s))

    def knocks_none(cid: str, s: np.ndarray) -> bool:
        # every crumb the brush meets lies in the V's middle, where it is carried along with this one
        return all(not gather_width <= segment_distance_2d(np.asarray(o, float), a, b) < sweep_clearance
                   for k, o in crumbs.items() if k != cid for a, b in legs(cid, s))

    lines = (ANGLES[:1], ANGLES[1:])
    found = {(cid, i): starts(cid, angles) for i, angles in enumerate(lines) for cid in order}
    # every crumb's own line (nearest crumb first), then the turned lines
    ways = [(cid, s, h) for i in range(len(lines)) for cid in order for s, h in found[(cid, i)]]
    square = min(np.inf if square_heading is None else square_heading, np.inf if max_heading is None else max_heading)
    tiers = (  # never a way that runs at a vase (it would push a crumb into it)
        lambda c, s, h: h <= square and off_crumbs(c, s),
        lambda c, s, h: h <= square and knocks_none(c, s),
        lambda c, s, h: off_crumbs(c, s),
        lambda c, s, h: True,
    )
    way = next(((c, s) for tier in tiers for c, s, h in ways if tier(c, s, h) and off_vases(c, s)), None)
    return way if way is not None else (None, np.asarray(fallback, float))


def next_pass(crumbs: Mapping[str, np.ndarray], vases: Sequence[np.ndarray], goal: np.ndarray,
              fallback: np.ndarray, *, bounds: tuple[np.ndarray, np.ndarray] | None = None,
              avoid: Sequence[tuple[np.ndarray, np.ndarray]] = (),
              max_heading: float | None = None,
              square_heading: float | None = None) -> tuple[str | None, np.ndarray, np.ndarray]:
    """The next sweep: its crumb (None: none clear), start (2,) m and goal (2,) m.

    The goal is ``goal`` (the pan) unless a vase stands on the crumb's straight line to it: then the
    crumb's :func:`via_point`, and a later pass takes it on from there to the pan. Parameters as
    :func:`pass_start`, with its defaults.
    """
    goal = np.asarray(goal, float)
    vases = [np.asarray(v, float) for v in vases]
    goals = {}
    for cid, c in crumbs.items():
        w = via_point(c, vases, goal, bounds=bounds, avoid=avoid, max_heading=max_heading)
        if w is not None:
            goals[cid] = w
    cid, start = pass_start(crumbs, vases, goal, fallback, bounds=bounds, avoid=avoid, goals=goals,
                            max_heading=max_heading, square_heading=square_heading)
    return cid, start, (goals.get(cid, goal) if cid is not None else goal)
