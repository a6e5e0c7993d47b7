"""Perceived obstacles -> the MPC's obstacle terms and the FCL check, built off the control loop.

A ``scene/obstacles`` message (vision_msgs/Detection3DArray, 3-D in ``PSM1_base``) arrives decoded
as a :class:`~wary.controller.wire.detections.DetectionTable` (the inbox reads at most
``max_detections`` of it, :mod:`.inbox`). A planar task takes each detection's projection onto its
plane (an obstacle above or below the plane still counts, conservatively). Each label is resolved in
the class catalogue (an unknown label gets the default class, logged once).

**Bounded work per tick.** Everything that grows with the scene happens in :meth:`SceneBuilder.build`,
which runs on the perception worker (:mod:`.planner`: a thread in the node, at once in tests): it
culls, ranks, builds the solver's terms and the FCL world, orients path-frame terms and answers the
current goal's claims, and hands over a finished :class:`ObstacleScene`, which the loop swaps in with
one assignment and never changes (but for :meth:`ObstacleTracker.orient` at a new motion, on at most
``max_obstacles`` terms). The loop's per-tick work is then bounded by ``max_obstacles`` (the solver)
and by the obstacles near the tool (the check's broad phase, :mod:`wary.controller.geometry.collision`).

**Culling** (:mod:`wary.controller.obstacles.culling`), around the tool position the scene was built
for (its *anchor*): an obstacle is *checked* (in the FCL world) when its class's keep-out (its
geometry's bounding radius, its safety margin, the tool's radius) comes within the horizon's reach
(``|vel| H dt``) plus :data:`SLACK` of the tool's region (the tip; in 3-D the shaft from the remote
centre of motion to the tip); it is a *solver candidate* when its term's reach (where it falls below
:data:`wary.controller.obstacles.terms.NEGLIGIBLE`, plus any standoff and catch) added to that keep-out
comes that close. Of the candidates, the ``max_obstacles`` nearest by clearance along the plan (the
stream's last plan, else the motion's nominal, else the tool) enter the solver; the rest are
*culled*. A candidate must also reach within :data:`PLAN_SLACK` of the plan or the tool: the plan moves
little between two scenes, and a term negligible wherever it could go would only cost solver time
(this is the solver's choice; the check's culling is the certified one above). Classes left out of
the collision check (``collision_check: false``) are never checked.
The culling holds while the tool stays within :data:`SLACK` of the anchor: past :data:`REFRESH`
the tracker asks the worker for a new scene, and past :data:`SLACK` while streaming it builds one
itself (counted as ``inline_builds``: the worker has fallen behind).

The status's ``perception`` section (:meth:`ObstacleTracker.summary`) reports, for the message in
use: the detections it declared (``received``), those read (``read``: at most ``max_detections``),
``culled``, ``in_solver`` and ``in_check``, the scene's build time, and ``repeats``: messages whose
detections were exactly those already in use (a static scene published again), which start no build.

When every solver term is a compiled Gaussian on the centre feature (learned classes are) the
solver's :class:`~wary.controller.problem.obstacle_set.ObstacleSet` does not depend on the plan and
is built with the scene; otherwise it is linearised each tick at the previous plan's positions.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from wary.controller.geometry.collision import CollisionWorld, HorizonCheck, ToolModel
from wary.controller.geometry.shapes import embed, rotation_of
from wary.controller.obstacles.claims import GoalClaim, goal_claims
from wary.controller.obstacles.culling import clearance_bounds, horizon_reach, nearest_by_clearance, within_reach
from wary.controller.obstacles.terms import HorizonObstacles, SceneObstacle, influence_radius
from wary.controller.problem.obstacle_set import ObstacleSet
from wary.controller.problem.reward import KIND_QUADRATIC
from wary.controller.service.frames import TaskFrame
from wary.controller.wire.codec import Detection
from wary.controller.wire.detections import DetectionTable

log = logging.getLogger("wary.service")

SLACK = 0.05  # m: how far the tool may move from a scene's anchor before its culling no longer holds
REFRESH = 0.025  # m: past this the tracker asks the worker for a scene around the new position
PLAN_SLACK = 0.05  # m: a solver term must reach this close to the plan (see the module doc)
STATUS_OBSTACLES = 32  # the status lists at most this many obstacles, nearest first
MAX_OBSTACLES = 16  # the solver's default


@dataclass(frozen=True)
class TrackedObstacle:
    """One obstacle as the controller uses it: id, label, resolved class, task position (d,) m."""

    key: str
    label: str
    cls: str
    position: np.ndarray
    size: np.ndarray | None
    orientation: np.ndarray | None = None  # (4,) [x, y, z, w] in the base frame, as detected


@dataclass(frozen=True)
class PerceptionHint:
    """What the loop knows that a scene is built around (task coordinates, m).

    ``tool`` (d,) the measured tool position (None before the first); ``plan`` (m, d) the stream's last
    planned positions, else the motion's nominal from its progress, else None; ``nominal`` (K+1, d) the
    motion's nominal (path-frame terms are oriented along it); ``goal`` (d,) the motion's goal.
    """

    tool: np.ndarray | None = None
    plan: np.ndarray | None = None
    nominal: np.ndarray | None = None
    goal: np.ndarray | None = None


@dataclass(frozen=True)
class _ClassInfo:
    """Per class: its entry; ``keepout`` m (safety margin + tool radius); ``body`` m (its own shape's
    bounding radius); ``influence`` m (its term's reach, standoff and catch); ``sized`` (a detected
    box gives its shape); ``checked`` (in the collision check)."""

    entry: object
    keepout: float
    body: float
    influence: float
    sized: bool
    checked: bool


@dataclass(frozen=True)
class ObstacleScene:
    """A finished obstacle set: what the solver and the FCL check see until the next one (never changed
    but for :meth:`ObstacleTracker.orient`).

    ``keys``, ``labels``, ``classes``, ``positions`` (m, d) m and ``sizes``: the *tracked* obstacles
    (checked or in the solver), nearest first along the plan; ``world`` their FCL world; ``solver``
    the terms of the ``solver_rows`` (k,) among them; ``static_set`` the solver's obstacle set when it
    does not depend on the plan. ``rows``: every detection read, for goals (:meth:`near`): positions
    (n, d) m, labels, sizes (n, 3) m (0: none) and ``reach`` (n,) m (keep-out plus term reach).
    ``anchor`` (d,) m: the tool position the culling was made around (None: no tool yet, nothing
    tracked). ``counts``: received, read, culled, in_solver, in_check. ``goal``/``claims``: the claims
    on the goal the scene was built for.
    """

    version: int
    keys: tuple[str, ...]
    labels: tuple[str, ...]
    classes: tuple[str, ...]
    positions: np.ndarray
    sizes: tuple[np.ndarray | None, ...]
    world: CollisionWorld
    solver: HorizonObstacles
    solver_rows: np.ndarray
    static_set: ObstacleSet | None
    anchor: np.ndarray | None
    row_positions: np.ndarray
    row_labels: tuple[str, ...]
    row_sizes: np.ndarray
    row_reach: np.ndarray
    counts: dict
    goal: np.ndarray | None = None
    claims: tuple[GoalClaim, ...] = ()
    build_ms: float = 0.0
    row_orientations: np.ndarray | None = None  # (n, 4) every detection's quaternion [x, y, z, w]
    orientations: tuple[np.ndarray, ...] = ()  # the tracked obstacles' quaternions

    @property
    def count(self) -> int:
        return len(self.keys)


class SceneBuilder:
    """Detections -> :class:`ObstacleScene` (the perception worker's work; see the module doc).

    Parameters
    ----------
    catalogue: the class catalogue. frame: the task frame (``dim`` 2 or 3).
    horizon: H steps of ``dt`` s. vel: (d,) the velocity limits, m/s (the horizon's reach).
    Q: (d, d) the tracking weight, 1/m^2 (goal claims). max_obstacles: the solver's K.
    tool: the tool's collision geometry.
    """

    def __init__(self, catalogue, frame: TaskFrame, horizon: int, vel: np.ndarray | None, dt: float | None,
                 Q: np.ndarray | None, max_obstacles: int = MAX_OBSTACLES, tool: ToolModel | None = None):
        self.catalogue = catalogue
        self.frame = frame
        self.dim = frame.dim
        self.horizon = int(horizon)
        self.tool = tool or ToolModel()
        self.shaft = self.tool.shaft and self.dim == 3
        # without limits (scripts), nothing is culled
        self.reach = np.inf if vel is None or dt is None else horizon_reach(vel, horizon, dt) + SLACK
        self.Q = np.eye(self.dim) if Q is None else np.asarray(Q, float)
        self.max_obstacles = int(max_obstacles)
        self._classes: dict[str, _ClassInfo] = {}

    def _info(self, label: str) -> _ClassInfo:
        info = self._classes.get(label)
        if info is None:
            e = self.catalogue.resolve(label)
            t = e.term(self.dim)
            spec = e.spec
            extra = (spec.standoff if spec.feature in ("centre", "push") else 0.0) + \
                (spec.catch if spec.feature == "push" else 0.0)
            g = spec.geometry
            info = _ClassInfo(e, float(spec.safety_margin) + max(self.tool.tip_radius, self.tool.shaft_radius),
                              float(e.shape(np.zeros(self.dim)).bounding_radius),
                              influence_radius(t.kind, t.weight, t.precision, t.margin) + abs(extra),
                              g is None or type(g).__name__ == "Box", bool(spec.collision_check))
            self._classes[label] = info
        return info

    def empty(self) -> ObstacleScene:
        """The scene of no message yet."""
        return self.build(DetectionTable.of(()), PerceptionHint(), 0)

    def rows(self, table: DetectionTable) -> tuple:
        """(positions (n, d) m, sizes (n, 3) m with 0 for none, class infos (n), keep-out radii (n,) m, each
        row's index (n,) into the distinct labels' infos, those infos)."""
        n = len(table)
        P = np.asarray(table.position, float).reshape(n, 3)
        pos = P if self.dim == 3 else P[:, :2] - self.frame.plane_origin[:2]
        sizes = np.asarray(table.size, float).reshape(n, 3)
        # per distinct label, not per detection: a detector repeats a few labels many times
        index: dict[str, int] = {}
        inv = np.fromiter((index.setdefault(lab, len(index)) for lab in table.labels), np.int64, n)
        distinct = [self._info(lab) for lab in index]
        infos = [distinct[i] for i in inv.tolist()]
        has = np.all(sizes > 0, axis=1)
        body = np.array([i.body for i in distinct], float)[inv]
        sized = np.array([i.sized for i in distinct], bool)[inv] & has
        body[sized] = 0.5 * np.linalg.norm(sizes[sized], axis=1)
        keepout = body + np.array([i.keepout for i in distinct], float)[inv]
        return pos, np.where(has[:, None], sizes, 0.0), infos, keepout, inv, distinct

    def build(self, table: DetectionTable, hint: PerceptionHint, version: int) -> ObstacleScene:
        """The scene of ``table`` around ``hint`` (see the module doc); ``version`` numbers it."""
        t0 = time.perf_counter()
        d, n = self.dim, len(table)
        pos, sizes, infos, keepout, inv, distinct = self.rows(table)
        influence = np.array([i.influence for i in distinct], float)[inv]
        checked_class = np.array([i.checked for i in distinct], bool)[inv]
        ids, labels = table.ids, table.labels
        tool = None if hint.tool is None else np.asarray(hint.tool, float)
        if tool is None:
            check = cand = np.zeros(n, bool)
        else:
            check = within_reach(pos, keepout, tool, self.reach, self.shaft) & checked_class
            cand = within_reach(pos, keepout + influence, tool, self.reach, self.shaft)
        plan = hint.plan if hint.plan is not None else (tool[None] if tool is not None else np.zeros((1, d)))
        if tool is not None:
            # the solver's terms matter only near the plan it refines: a term negligible everywhere within
            # PLAN_SLACK of the plan (and the tool) is left out (quality, not safety: the check keeps its reach)
            near_plan = np.vstack([plan, tool[None]])
            c = np.flatnonzero(cand)
            cand[c] = clearance_bounds(pos[c], keepout[c] + influence[c], near_plan) <= PLAN_SLACK
        idx = np.flatnonzero(cand)
        solver_idx = idx[nearest_by_clearance(pos[idx], keepout[idx], plan, self.max_obstacles)]
        tracked = np.union1d(np.flatnonzero(check), solver_idx)
        order = nearest_by_clearance(pos[tracked], keepout[tracked], plan, tracked.shape[0])
        tracked = tracked[order]
        in_solver = np.isin(tracked, solver_idx)
        rows = np.flatnonzero(in_solver)
        quats = np.asarray(table.orientation, float).reshape(n, 4)
        obstacles = [SceneObstacle(table.labels[i], pos[i], sizes[i] if np.any(sizes[i] > 0) else None, quats[i])
                     for i in tracked]
        solver = HorizonObstacles([obstacles[r] for r in rows], self.catalogue, d, self.horizon, tool=self.tool)
        if hint.nominal is not None:
            solver.orient(hint.nominal)
        if rows.shape[0] == len(obstacles):
            world = solver.world
        else:
            shapes = [infos[i].entry.shape(pos[i], sizes[i] if np.all(sizes[i] > 0) else None,
                                           rotation_of(quats[i])) for i in tracked]
            world = CollisionWorld(shapes, np.array([infos[i].entry.spec.safety_margin for i in tracked], float),
                                   self.tool, d, checked=checked_class[tracked])
        scene = ObstacleScene(
            version, tuple(ids[i] or f"{labels[i]}#{i}" for i in tracked), tuple(labels[i] for i in tracked),
            tuple(infos[i].entry.name for i in tracked), pos[tracked].reshape(-1, d),
            tuple(o.size for o in obstacles), world, solver, rows, _static_set(solver),
            None if tool is None else tool.copy(), pos, tuple(table.labels), sizes, keepout + influence,
            {"received": int(table.total), "read": n, "culled": int(n - tracked.shape[0]),
             "in_solver": int(rows.shape[0]), "in_check": int(np.count_nonzero(check))})
        scene = _with(scene, row_orientations=quats, orientations=tuple(quats[i] for i in tracked))
        if hint.goal is not None:
            near = near_terms(scene, self.catalogue, hint.goal, hint.nominal, self.horizon, self.tool)
            claims = tuple(goal_claims(near, np.asarray(hint.goal, float), self.Q))
            scene = _with(scene, goal=np.array(hint.goal, float), claims=claims)
        return _with(scene, build_ms=1000 * (time.perf_counter() - t0))


def _with(scene: ObstacleScene, **changes) -> ObstacleScene:
    from dataclasses import replace

    return replace(scene, **changes)


def _static_set(solver: HorizonObstacles) -> ObstacleSet | None:
    """The solver's obstacle set when it does not depend on the plan (centre features, compiled kernels)."""
    if solver.count == 0:
        return ObstacleSet.empty(solver.horizon + 1, solver.dim)
    if all(f == "centre" for f in solver.feature) and not np.any(solver.kind == KIND_QUADRATIC):
        return solver.build(np.zeros((solver.horizon + 1, solver.dim)))
    return None


def near_terms(scene: ObstacleScene, catalogue, goal: np.ndarray, nominal: np.ndarray | None, horizon: int,
               tool: ToolModel) -> HorizonObstacles:
    """The terms of every detection read whose reach (keep-out plus term) covers ``goal`` (d,) m, oriented
    along ``nominal`` (K+1, d) when given: what a goal's claims are judged on."""
    g = np.asarray(goal, float)
    d = g.shape[0]
    shaft = tool.shaft and d == 3
    near = np.flatnonzero(within_reach(scene.row_positions, scene.row_reach, g, 0.0, shaft)) \
        if scene.row_positions.shape[0] else np.zeros(0, np.int64)
    quats = scene.row_orientations
    obs = [SceneObstacle(scene.row_labels[i], scene.row_positions[i],
                         scene.row_sizes[i] if np.any(scene.row_sizes[i] > 0) else None,
                         None if quats is None else quats[i]) for i in near]
    terms = HorizonObstacles(obs, catalogue, d, horizon, tool=tool)
    if nominal is not None and obs:
        terms.orient(nominal)
    return terms


def loop_hint(position: np.ndarray | None, frame: TaskFrame, machine, dt: float, horizon: int) -> PerceptionHint:
    """What the loop knows now, for the next scene: the tool at ``position`` (3,) m in the base frame (None:
    no pose yet), the stream's last plan (else the motion's nominal from its progress), the motion's
    nominal and goal; ``machine`` the state machine (:mod:`.states`), ``dt`` s, ``horizon`` H."""
    tool = None if position is None else frame.to_task(position)
    stream, motion = machine.stream, machine.motion
    plan = nominal = goal = None
    if motion is not None:
        nominal, goal = motion.nominal.x, motion.goal
        k = min(int(motion.progress / dt), nominal.shape[0] - 1)
        plan = nominal[k:k + horizon + 1]
    if stream is not None:
        plan = stream.X[:, :frame.dim]
    return PerceptionHint(tool, plan, nominal, goal)


def detections_to_obstacles(detections: Sequence[Detection], frame: TaskFrame) -> list[SceneObstacle]:
    """Detections (3-D, ``PSM1_base``) -> obstacles in task coordinates; an all-zero size means none."""
    out = []
    for d in detections:
        size = np.array(d.size, float)
        out.append(SceneObstacle(d.class_id, frame.to_task(d.position), size if np.any(size > 0) else None,
                                 np.array(d.orientation, float)))
    return out


def obstacle_keys(detections: Sequence[Detection]) -> list[str]:
    """A stable key per detection: its tracking id, else ``label#index``."""
    return [d.id or f"{d.class_id}#{i}" for i, d in enumerate(detections)]


@dataclass
class _Mailbox:
    """The newest scene a worker finished, taken once by the loop."""

    scene: ObstacleScene | None = None
    lock: threading.Lock = field(default_factory=threading.Lock)

    def put(self, scene: ObstacleScene) -> None:
        with self.lock:
            if self.scene is None or scene.version > self.scene.version:
                self.scene = scene

    def take(self) -> ObstacleScene | None:
        with self.lock:
            scene, self.scene = self.scene, None
        return scene


class ObstacleTracker:
    """The loop's view of the obstacles: the scene in use, swapped for the worker's newer ones.

    Parameters
    ----------
    catalogue: the class catalogue (built-ins, plugins, the model's learned classes).
    dim: the task dimension. horizon: H.
    frame: the task frame (default: the base frame for 3-D, a plane at the origin for 2-D).
    vel: (d,) the velocity limits, m/s, and ``dt`` s: the horizon's reach (None: nothing is culled).
    Q: (d, d) the tracking weight, 1/m^2, for goal claims. max_obstacles: the solver's K.
    """

    def __init__(self, catalogue, dim: int, horizon: int, *, frame: TaskFrame | None = None,
                 vel: np.ndarray | None = None, dt: float | None = None, Q: np.ndarray | None = None,
                 max_obstacles: int = MAX_OBSTACLES):
        self.catalogue = catalogue
        self.dim = dim
        self.horizon = horizon
        self.builder = SceneBuilder(catalogue, frame or TaskFrame(dim), horizon, vel, dt, Q, max_obstacles)
        self.scene = self.builder.empty()
        self.rebuilds = 0  # scenes swapped in
        self.moves = 0  # kept for the pipeline's change test: scenes are never moved in place
        self.repeats = 0  # messages whose detections were those of the scene in use: not built again
        self.inline_builds = 0
        self._version = 0
        self._table: DetectionTable | None = None
        self._hint = PerceptionHint()
        self._nominal: np.ndarray | None = None
        self._requested = -1  # the version last requested from the worker
        self._mailbox = _Mailbox()
        self._worker = None
        self._cached: ObstacleSet | None = self.scene.static_set
        self._claims: dict[bytes, tuple[GoalClaim, ...]] = {}
        self._oriented = 0

    # ------------------------------------------------------------------------------ the loop's side

    def _request(self, worker, hint: PerceptionHint) -> None:
        if self._table is None:
            return
        self._version += 1
        self._requested = version = self._version
        table, builder, box = self._table, self.builder, self._mailbox

        def job() -> None:
            box.put(builder.build(table, hint, version))

        (worker or self._worker or _run_now)(job)

    def advance(self, table: DetectionTable | None, hint: PerceptionHint, worker, streaming: bool) -> bool:
        """One tick: a new message ``table`` (or None) is handed to ``worker`` (a callable that runs a job
        off the loop); a finished scene is swapped in; a scene whose anchor the tool (``hint.tool``) has
        left by :data:`REFRESH` is asked for again, and past :data:`SLACK` while ``streaming`` built here.
        Returns True when a new scene was swapped in."""
        self._worker = worker
        if hint.nominal is None and self._nominal is not None:
            hint = PerceptionHint(hint.tool, hint.plan, self._nominal, hint.goal)
        self._hint = hint
        if table is not None:
            # a static scene published again (a simulator, a tracker holding still objects) is not built
            # again: the anchor's drift below still asks for a scene around the tool when it moves on
            same = self._table is not None and self._table.same_detections(table)
            self._table = table
            if not same:
                self._request(worker, hint)
            else:
                self.repeats += 1
        new = self._mailbox.take()
        swapped = new is not None and new.version > self.scene.version
        if swapped:
            self._install(new)
        if self._table is None or hint.tool is None:
            return swapped
        a = self.scene.anchor
        drift = np.inf if a is None else float(np.linalg.norm(hint.tool - a))
        if drift > SLACK and streaming:
            self.inline_builds += 1
            self._version += 1
            self._install(self.builder.build(self._table, hint, self._version))
            self._requested = self._version
            return True
        if drift > REFRESH and self._requested <= self.scene.version:
            self._request(worker, hint)
        return swapped

    def _install(self, scene: ObstacleScene) -> None:
        self.scene = scene
        self._cached = scene.static_set
        self._claims = {}
        self.rebuilds += 1

    def orient(self, nominal: np.ndarray) -> None:
        """Orient path-frame terms along a new nominal path (K+1, d), m: the scene's (at most K) solver
        terms here, and the next scenes' on the worker (asked for at once)."""
        self._nominal = np.asarray(nominal, float)
        self._oriented = self._version  # scenes asked for before this were built along another nominal
        self.scene.solver.orient(self._nominal)
        self._cached = _static_set(self.scene.solver)
        self._claims = {}
        h = self._hint
        self._hint = PerceptionHint(h.tool, self._nominal[: self.horizon + 1], self._nominal, h.goal)
        self._request(self._worker, self._hint)

    # ------------------------------------------------------------------------------ what the tick reads

    @property
    def count(self) -> int:
        """The obstacles tracked (checked or in the solver)."""
        return self.scene.count

    @property
    def keys(self) -> list[str]:
        return list(self.scene.keys)

    @property
    def terms(self) -> HorizonObstacles:
        """The solver's terms (at most ``max_obstacles``)."""
        return self.scene.solver

    @property
    def static(self) -> bool:
        """True when the solver's terms do not depend on the plan (centre features, compiled kernels)."""
        return self._cached is not None

    def obstacles(self) -> list[TrackedObstacle]:
        s = self.scene
        quats = s.orientations or (None,) * len(s.keys)
        return [TrackedObstacle(k, lab, c, np.array(p), z, q)
                for k, lab, c, p, z, q in zip(s.keys, s.labels, s.classes, s.positions, s.sizes, quats, strict=True)]

    def positions(self) -> np.ndarray:
        """(n, d) tracked obstacle positions, m."""
        return self.scene.positions

    def obstacle_set(self, predicted: np.ndarray, shift: float | None = None) -> ObstacleSet:
        """The solver's terms for this tick, linearised at predicted positions (H+1, d) when needed; ``shift``
        model steps since the last tick's (None: a new stream; see ``HorizonObstacles.build``)."""
        if self._cached is not None:
            return self._cached
        return self.scene.solver.build(predicted, shift)

    def check(self, positions: np.ndarray) -> HorizonCheck:
        """FCL check of planned positions (m, d): tool tip (and shaft in 3-D) against every tracked obstacle's
        inflated geometry (a broad phase first); ``collision_obstacle`` indexes :meth:`obstacles`."""
        return self.scene.world.check(positions)

    def clearances(self, position: np.ndarray, limit: int | None = None) -> np.ndarray:
        """Exact FCL clearance (n,) m of the tool tip at ``position`` (d,) from the first ``limit`` tracked
        obstacles' inflated geometry (all: None)."""
        p = embed(np.asarray(position, float))
        n = self.count if limit is None else min(limit, self.count)
        return np.array([self.scene.world.clearance(0, p, o) for o in range(n)], float)

    def goal_claims(self, goal: np.ndarray, Q: np.ndarray) -> tuple[GoalClaim, ...]:
        """The claims on ``goal`` (d,) m by the detections whose reach covers it (the scene's own answer when
        it was built for this goal and not re-oriented since; else judged here, on those few)."""
        g = np.asarray(goal, float)
        s = self.scene
        if s.goal is not None and np.array_equal(s.goal, g) and s.version > self._oriented:
            return s.claims
        key = g.tobytes()
        if key not in self._claims:
            near = near_terms(s, self.catalogue, g, self._nominal, self.horizon, self.builder.tool)
            self._claims[key] = tuple(goal_claims(near, g, Q))
        return self._claims[key]

    def summary(self) -> dict:
        """The status's ``perception`` section (see the module doc)."""
        s = self.scene
        return {**s.counts, "scene": s.version, "build_ms": round(s.build_ms, 3), "inline_builds": self.inline_builds,
                "repeats": self.repeats,
                "max_obstacles": self.builder.max_obstacles}


def _run_now(job) -> None:
    job()
