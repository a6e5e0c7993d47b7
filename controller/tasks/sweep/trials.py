"""Trials of the sweeping task, without I/O: where the objects go, how a trial is scored, the summary.

**Placements**, two rules (``wary sweep --placement``):

* ``spread`` (the default, :func:`sample_spread`): 1 to 3 crumbs (as many as the scene has, at most;
  the count uniform) and one vase, each uniformly over the *region the demonstrations cover*: the
  axis-aligned box spanned by every place where an object stood in a demonstration, whatever its
  class (:func:`demonstrated_region`; for the shipped ones x 31-101 mm, y -24..25 mm, along the
  stroke from P_I at the origin to the goal in the pan at x 142 mm: crumbs were shown at 31-57 mm,
  vases at 71-101 mm, so a crumb may now lie past the vase, or the vase before every crumb).
  Crumbs stand at least ``crumb_gap`` m apart (centres; by default their size times 1 + sqrt 2, so
  that the gap between two of them is at least their size whatever their yaws); the vase stands
  off every crumb's straight line to the goal, at least ``line_clearance`` m from that segment (by
  default the vase's radius plus the brush's half width: pushed straight, a crumb's brush would
  miss it), ``min_gap`` m from every crumb, and clear of every crumb's run-up: at least
  ``run_up_clearance`` m (:data:`.passes.VASE_CLEARANCE`, 40 mm) from the point ``run_up`` m
  (:data:`.passes.BEHIND`, 30 mm) behind the crumb on its line from the goal, where the brush is set
  down to push it. Without that last condition a crumb lying up to about 70 mm in front of the vase
  could only be pushed from a start turned 70 degrees or more off its line (anything nearer puts the
  tool inside the vase's 32 mm protective-stop ring), that is sideways, and the crumb is lost. The
  scene's crumbs a trial does not use are put aside, off the work area (:data:`PARKING`, 15 cm and
  more from the stroke, beyond any term's reach), and are not scored.
* ``demonstrated`` (:func:`sample_placements`, the first sessions' trials): every loose object near
  a place where an object of its class stood in a demonstration: one of those places at random,
  moved by up to ``jitter`` m in a random direction (uniform over the disc).

Either way each object gets a random yaw, and a draw is kept only if the objects stand at least
``min_gap`` m apart (centres) and at least ``start_clearance`` m from the tool's start (the brush
starts there), else drawn again.

**Score.** A trial succeeds when every crumb ends in the pan (the simulator's ``in_pan``: centre
over the pan's floor, resting on it) and nothing touched the vase (the simulator's touch counters
since the placement: the brush, the arm, a crumb, the pan; the table it stands on is not counted).
Positions are plane coordinates (m) unless named ``_base``; times s.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field

import numpy as np
from wary.controller.tasks.sweep.passes import BEHIND, VASE_CLEARANCE
from wary.controller.tasks.sweep.scene import CRUMB, VASE

#: Where unused crumbs are put aside, plane coordinates (m): behind the start and off to the sides,
#: 15-21 cm from the stroke and the pan, on the simulator's 50 cm table.
VASE_TRIES = 50  # draws of the other objects per draw of the crumbs (sample_spread)
PARKING = np.array([[-0.08, 0.15], [-0.08, -0.15], [-0.11, 0.17], [-0.11, -0.17]])


@dataclass(frozen=True)
class ObjectPlacement:
    """Where one loose object starts a trial: its id (as on ``scene/obstacles``), class, (x, y) m, yaw rad.

    ``parked``: put aside for this trial (not part of it, not scored).
    """

    id: str
    cls: str
    xy: np.ndarray
    yaw: float
    parked: bool = False


def demonstrated_places(demos) -> dict[str, np.ndarray]:
    """Per class, the (n, 2) positions (m) where its objects stood in the demonstrations."""
    out: dict[str, list] = {}
    for d in demos:
        for o in d.obstacles:
            out.setdefault(o.class_name, []).append(np.asarray(o.position, float)[:2])
    return {c: np.array(v) for c, v in out.items()}


def sample_placements(rng: np.random.Generator, objects: Sequence[tuple[str, str]],
                      places: Mapping[str, np.ndarray], *, start: np.ndarray, jitter: float = 0.008,
                      min_gap: float = 0.035, start_clearance: float = 0.025,
                      max_draws: int = 1000) -> list[ObjectPlacement]:
    """Draw one trial's placements (see the module docstring).

    Parameters
    ----------
    objects: (id, class) of every loose object. places: demonstrated positions per class (n, 2), m.
    start: the tool's start (2,), m. jitter, min_gap, start_clearance: m.
    """
    for cid in {c for _, c in objects}:
        if cid not in places or len(places[cid]) == 0:
            raise ValueError(f"no demonstration shows an object of class {cid!r}: nowhere to place it")
    start = np.asarray(start, float)
    for _ in range(max_draws):
        out = []
        for oid, cls in objects:
            base = places[cls][rng.integers(len(places[cls]))]
            r = jitter * np.sqrt(rng.uniform())
            a = rng.uniform(-np.pi, np.pi)
            xy = base + r * np.array([np.cos(a), np.sin(a)])
            out.append(ObjectPlacement(oid, cls, xy, float(rng.uniform(-np.pi, np.pi))))
        pts = np.array([o.xy for o in out])
        gaps = np.linalg.norm(pts[:, None] - pts[None], axis=2) + np.eye(len(out)) * 1e9
        if np.all(gaps >= min_gap) and np.all(np.linalg.norm(pts - start, axis=1) >= start_clearance):
            return out
    raise ValueError(f"could not place {len(objects)} objects {min_gap} m apart in {max_draws} draws")


def demonstrated_region(places: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The box (lower (2,), upper (2,)) m spanned by every class's demonstrated positions ``places[c]`` (n, 2)."""
    pts = np.concatenate([np.asarray(v, float).reshape(-1, 2) for v in places.values()])
    if not len(pts):
        raise ValueError("no demonstration shows an object: no region to place objects over")
    return np.min(pts, axis=0), np.max(pts, axis=0)


def sample_spread(rng: np.random.Generator, objects: Sequence[tuple[str, str]],
                  region: tuple[np.ndarray, np.ndarray], *, start: np.ndarray, goal: np.ndarray,
                  crumb_size: float = 0.010, line_clearance: float = 0.025, min_gap: float = 0.035,
                  start_clearance: float = 0.025, run_up: float = BEHIND, run_up_clearance: float = VASE_CLEARANCE,
                  max_crumbs: int = 3, max_draws: int = 10000) -> list[ObjectPlacement]:
    """Draw one trial's placements by the ``spread`` rule (see the module docstring).

    Parameters
    ----------
    objects: (id, class) of every loose object (crumbs and vases; in the scene's order). region: the box
        (lower (2,), upper (2,)) m the objects are drawn over (:func:`demonstrated_region`).
    start, goal: the tool's start and goal (2,), m. crumb_size: a crumb's side, m (the crumbs' gap is
        ``crumb_size * (1 + sqrt 2)`` between centres). line_clearance: the vase's least distance to a crumb's
        segment to the goal, m. min_gap: the vase's least distance to a crumb, m. start_clearance: m.
        run_up, run_up_clearance: the vase stays ``run_up_clearance`` m from the point ``run_up`` m behind each
        crumb on its line from the goal, m.
    max_crumbs: the most crumbs a trial uses (fewer if the scene has fewer). max_draws: draws of the crumbs,
        each with up to ``VASE_TRIES`` draws of the other objects, before giving up (ValueError).
    """
    crumbs = [(i, c) for i, c in objects if c == CRUMB]
    others = [(i, c) for i, c in objects if c != CRUMB]
    if not crumbs:
        raise ValueError("the scene has no crumb to sweep")
    if len(crumbs) > max_crumbs + len(PARKING):
        raise ValueError(f"{len(crumbs)} crumbs: at most {max_crumbs + len(PARKING)} (the parking places)")
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    n = int(rng.integers(1, min(max_crumbs, len(crumbs)) + 1))
    gap = crumb_size * (1.0 + np.sqrt(2.0))

    lo, hi = (np.asarray(v, float) for v in region)
    span = hi - lo
    sx, sy = float(start[0]), float(start[1])
    gx, gy = float(goal[0]), float(goal[1])

    def draw() -> np.ndarray:
        # the same numbers as rng.uniform(lo, hi) at a sixth of its cost (the draws are most of the time)
        return lo + span * rng.random(2)

    def lines_of(q: np.ndarray) -> tuple[float, ...]:
        """A crumb's centre, its segment to the goal and its run-up point as floats, for ``clear``."""
        qx, qy = float(q[0]), float(q[1])
        dx, dy = gx - qx, gy - qy
        dd = dx * dx + dy * dy
        far = max(math.sqrt(dd), 1e-12)
        return qx, qy, dx, dy, dd, qx - run_up * dx / far, qy - run_up * dy / far

    def clear(p: np.ndarray, used: list[tuple[float, ...]]) -> bool:
        px, py = float(p[0]), float(p[1])
        if math.hypot(px - sx, py - sy) < start_clearance:
            return False
        for qx, qy, dx, dy, dd, rx, ry in used:
            if math.hypot(px - qx, py - qy) < min_gap or math.hypot(px - rx, py - ry) < run_up_clearance:
                return False
            u = 0.0 if dd == 0.0 else min(max(((px - qx) * dx + (py - qy) * dy) / dd, 0.0), 1.0)
            if math.hypot(px - (qx + u * dx), py - (qy + u * dy)) < line_clearance:  # segment_distance_2d
                return False
        return True

    for _ in range(max_draws):
        used = [draw() for _ in range(n)]
        if any(np.linalg.norm(p - start) < start_clearance for p in used):
            continue
        if any(np.linalg.norm(used[a] - used[b]) < gap for a in range(n) for b in range(a)):
            continue
        lines = [lines_of(q) for q in used]
        rest: list[np.ndarray] = []
        for _ in range(VASE_TRIES):
            rest = [draw() for _ in others]
            if all(clear(p, lines) for p in rest) and all(
                    np.linalg.norm(rest[a] - rest[b]) >= min_gap for a in range(len(rest)) for b in range(a)):
                break
        else:
            continue
        out = [ObjectPlacement(i, c, xy, float(rng.uniform(-np.pi, np.pi)))
               for (i, c), xy in zip(crumbs[:n], used, strict=True)]
        out += [ObjectPlacement(i, CRUMB, PARKING[k].copy(), 0.0, parked=True)
                for k, (i, _) in enumerate(crumbs[n:])]
        out += [ObjectPlacement(i, c, xy, float(rng.uniform(-np.pi, np.pi)))
                for (i, c), xy in zip(others, rest, strict=True)]
        order = {oid: k for k, (oid, _) in enumerate(objects)}
        return sorted(out, key=lambda p: order[p.id])
    raise ValueError(f"could not place {n} crumb(s) and {len(others)} other object(s) by the spread rule "
                     f"in {max_draws} draws")


#: The placement rules (``wary sweep --placement``), the default first.
PLACEMENT_RULES = ("spread", "demonstrated")


def draw_trials(rng: np.random.Generator, rule: str, n: int, objects: Sequence[tuple[str, str]],
                places: Mapping[str, np.ndarray], *, start: np.ndarray, goal: np.ndarray, jitter: float = 0.008,
                min_gap: float = 0.035, line_clearance: float = 0.025) -> list[list[ObjectPlacement]]:
    """The placements of ``n`` trials in trial order by ``rule`` (:data:`PLACEMENT_RULES`; module docstring).

    ``demonstrated`` uses the scene's first crumb and puts its other crumbs aside. Parameters as
    :func:`sample_spread` and :func:`sample_placements`; ``places`` per class (m, 2) m.
    """
    if rule == "spread":
        region = demonstrated_region(places)
        return [sample_spread(rng, objects, region, start=start, goal=goal, line_clearance=line_clearance,
                              min_gap=min_gap) for _ in range(n)]
    if rule != "demonstrated":
        raise ValueError(f"unknown placement rule {rule!r} (known: {', '.join(PLACEMENT_RULES)})")
    crumbs = [o for o in objects if o[1] == CRUMB]
    used = [o for o in objects if o[1] != CRUMB or o is crumbs[0]]
    aside = [ObjectPlacement(i, CRUMB, PARKING[k].copy(), 0.0, parked=True) for k, (i, _) in enumerate(crumbs[1:])]
    order = {oid: k for k, (oid, _) in enumerate(objects)}
    return [sorted(sample_placements(rng, used, places, start=start, jitter=jitter, min_gap=min_gap) + aside,
                   key=lambda p: order[p.id]) for _ in range(n)]


@dataclass
class TrialResult:
    """One trial's outcome.

    Parameters
    ----------
    index: trial number from 0. placements: id -> [x, y] m, plane coordinates, where it started (the
    crumbs put aside are left out).
    crumbs_in_pan: id -> whether it ended in the pan. vase_touches: vase id -> {thing: physics steps}.
    vase_displacement_m: vase id -> how far it moved (m). time_s: from the goal to the controller's end.
    end_state, end_reason: the controller's final state (``holding``, ``stopped``, ...) and why.
    protective_stops: pauses the controller made. min_vase_distance_m: closest the tool tip came to
    a vase's axis (m). crumb_final: id -> [x, y] m where it ended. error: why the trial did not
    finish (a timeout). resumes: the transient stops after which the goal was sent again.
    pair: which simulator + controller pair ran it (``--jobs``). crumb_paths: id -> its [x, y] m on
    ``scene/obstacles`` while the controller swept, at most every ``PATH_STEP`` m. passes: each sweep of the
    trial (:mod:`.passes`): the crumb it started behind (None: from the task's start), its start [x, y] m,
    its time s and end state. starved: the simulator's evidence that it was starved of CPU during the trial
    (``sim/status`` counters that moved, :func:`wary.controller.client.starvation.starvation_evidence`),
    or None.
    """

    index: int
    placements: dict[str, list[float]]
    crumbs_in_pan: dict[str, bool]
    vase_touches: dict[str, dict[str, int]]
    vase_displacement_m: dict[str, float]
    time_s: float
    end_state: str
    end_reason: str = ""
    protective_stops: int = 0
    min_vase_distance_m: float | None = None
    crumb_final: dict[str, list[float]] = field(default_factory=dict)
    error: str = ""
    resumes: list[str] = field(default_factory=list)
    pair: int = 0
    crumb_paths: dict[str, list[list[float]]] = field(default_factory=dict)
    passes: list[dict] = field(default_factory=list)
    starved: str | None = None

    @property
    def crumb_ok(self) -> bool:
        return bool(self.crumbs_in_pan) and all(self.crumbs_in_pan.values())

    @property
    def vase_contacts(self) -> int:
        return int(sum(sum(t.values()) for t in self.vase_touches.values()))

    @property
    def success(self) -> bool:
        return self.crumb_ok and self.vase_contacts == 0 and not self.error

    def as_dict(self) -> dict:
        d = asdict(self)
        d.update(success=self.success, crumb_ok=self.crumb_ok, vase_contacts=self.vase_contacts)
        return d


def score(index: int, placements: Sequence[ObjectPlacement], report: Mapping, to_plane, *, time_s: float,
          end_state: str, end_reason: str = "", protective_stops: int = 0,
          tool_path: np.ndarray | None = None) -> TrialResult:
    """Score a trial from the simulator's final ``sim/objects`` report.

    Parameters
    ----------
    report: the ``<arm>/sim/objects`` JSON document after the trial (see :mod:`wary.controller.tasks.sweep.wire`).
    to_plane: maps base-frame points (n, 3) m to plane coordinates (n, 2) m.
    tool_path: the measured tool tip (n, 2), m, plane coordinates, for the closest approach to the vase.
    """
    by_id = {o["id"]: o for o in report["objects"]}
    start = {p.id: p for p in placements}
    missing = sorted(set(start) - set(by_id))
    if missing:
        raise ValueError(f"sim/objects does not report {', '.join(missing)}")
    placements = [p for p in placements if not p.parked]
    crumbs = {p.id: bool(by_id[p.id]["in_pan"]) for p in placements if p.cls == CRUMB}
    finals = {p.id: to_plane(np.array([by_id[p.id]["position"]]))[0] for p in placements}
    vases = [p for p in placements if p.cls == VASE]
    touches = {p.id: {k: int(v) for k, v in by_id[p.id]["touches"].items()} for p in vases}
    moved = {p.id: float(np.linalg.norm(finals[p.id] - p.xy)) for p in vases}
    closest = None
    if tool_path is not None and len(tool_path) and vases:
        closest = float(min(np.min(np.linalg.norm(tool_path - p.xy, axis=1)) for p in vases))
    return TrialResult(index, {p.id: [round(float(v), 5) for v in p.xy] for p in placements}, crumbs, touches,
                       moved, round(float(time_s), 3), end_state, end_reason, int(protective_stops), closest,
                       {k: [round(float(v), 5) for v in finals[k]] for k in crumbs})


PATH_STEP = 0.001  # m between the points of a crumb's path in the results


def thin_path(path: np.ndarray, step: float = PATH_STEP) -> list[list[float]]:
    """The points of a path (n, 2) m each at least ``step`` m from the last kept (and the end), rounded to 0.1 mm."""
    path = np.asarray(path, float).reshape(-1, 2)
    keep: list[np.ndarray] = []
    for p in path:
        if not keep or np.linalg.norm(p - keep[-1]) >= step:
            keep.append(p)
    if len(path) and (len(keep) < 2 or not np.array_equal(keep[-1], path[-1])):
        keep.append(path[-1])
    return [[round(float(v), 4) for v in p] for p in keep]


def exit_status(summary: Mapping, min_success: float) -> int:
    """``wary sweep``'s exit status: 1 if the share of crumbs in the pan is below ``min_success`` (0-1) or any
    trial touched a vase, else 0."""
    share = summary.get("crumb_share")
    return 1 if (share is None or share < min_success or summary.get("trials_touching_vase", 0) > 0) else 0


def summarise(results: Sequence[TrialResult]) -> dict:
    """The figures over all trials (counts, rates, worst cases).

    ``crumb_in_pan`` counts trials with every crumb in the pan; ``crumbs``/``crumbs_in_pan``/``crumb_share``
    count the crumbs themselves over all trials (what ``--min-success`` is compared with).
    """
    n = len(results)
    crumbs = sum(len(r.crumbs_in_pan) for r in results)
    crumbs_in = sum(sum(bool(v) for v in r.crumbs_in_pan.values()) for r in results)
    times = np.array([r.time_s for r in results], float) if n else np.zeros(0)
    dist = [r.min_vase_distance_m for r in results if r.min_vase_distance_m is not None]
    moved = [m for r in results for m in r.vase_displacement_m.values()]
    return {
        "trials": n,
        "crumb_in_pan": sum(r.crumb_ok for r in results),
        "crumb_in_pan_rate": round(sum(r.crumb_ok for r in results) / n, 4) if n else None,
        "crumbs": crumbs,
        "crumbs_in_pan": crumbs_in,
        "crumb_share": round(crumbs_in / crumbs, 4) if crumbs else None,
        "trials_touching_vase": sum(r.vase_contacts > 0 for r in results),
        "vase_contact_steps": sum(r.vase_contacts for r in results),
        "vase_displacement_max_m": round(max(moved), 6) if moved else None,
        "successes": sum(r.success for r in results),
        "success_rate": round(sum(r.success for r in results) / n, 4) if n else None,
        "time_s": {"mean": round(float(times.mean()), 3), "min": round(float(times.min()), 3),
                   "max": round(float(times.max()), 3)} if n else None,
        "min_vase_distance_m": round(min(dist), 5) if dist else None,
        "protective_stops": sum(r.protective_stops for r in results),
        "goal_resent": sum(len(r.resumes) for r in results),
        "passes": sum(len(r.passes) for r in results),
        "end_states": {s: sum(r.end_state == s for r in results) for s in sorted({r.end_state for r in results})},
        "errors": sum(bool(r.error) for r in results),
    }
