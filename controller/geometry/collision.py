"""The collision world (python-fcl): the tool against every obstacle's geometry plus its margin.

The tool is a tip sphere plus, for spatial (3-D) tasks, a shaft capsule from the tip back to the
remote centre of motion, the origin of the arm base frame (PSM1_base). Planar tasks have no shaft:
the tool is the tip in the plane z = 0 (see :mod:`.shapes`).

Each obstacle is held in its own frame (its centre at the origin, its own axes: an oriented
shape's ``rotation``), and tool parts are placed relative to it, turned into its axes: python-fcl's
nearest points for mesh-versus-shape pairs come back in the objects' local frames, so keeping the
obstacle at the identity makes every answer unambiguous. An oriented shape's bounds below are its
bounding sphere and its turned bounding box (``Shape.bound_kind``).

Inflation by the safety margin is exact (Minkowski): a part is in collision when its FCL distance
to the bare geometry is at most the margin, so a box's inflated corners are rounded, not square.

:meth:`CollisionWorld.check` answers a planned horizon with few FCL calls: certified lower bounds
(:mod:`.clearance`: closed form for the tip against primitives, a bracketed convex search for the
shaft, bounding volumes for meshes) rank the (step, obstacle, part) pairs, and exact FCL distances
are taken in that order only until no remaining bound can beat the best (branch and bound); pairs
whose bound allows contact are checked in step order until one is in contact, so the first
colliding step and the minimum clearance are exact answers, not the bounds'. Against an axis-aligned
sphere, box, cylinder or capsule the exact answer comes from :mod:`.clearance` itself (the tip's distance
in closed form, the shaft's by the convex search run to ~1e-11 m) instead of an FCL call: a call costs
0.1-0.3 ms from Python, most of a 3-D tick's check, and FCL's GJK reads the shaft up to ~0.1 mm far
where the shaft is nearly vertical, the unsafe side. Oriented shapes and meshes go to FCL.

**Broad phase.** Before any bound, an FCL ``DynamicAABBTreeCollisionManager`` over every checked
obstacle's bounding sphere (its geometry's bounding radius plus its margin) answers which of them
overlap the horizon's box: the box of the planned tool positions grown by the tip's radius (and, with
the shaft, holding the remote centre of motion, grown by the shaft's radius), plus ``clearance_range``
(default :data:`CLEARANCE_RANGE`). Only those are bounded and checked, so a check costs in proportion
to the obstacles near the tool, not to the scene's (the tree's query is logarithmic in the rest).
Contacts are found exactly as before, and so is the minimum clearance whenever it is within
``clearance_range``: an obstacle that comes that close has its sphere in the box. A minimum beyond it
is that of the near obstacles, or infinite with none near: in either case more than the range.
With at most :data:`SMALL_SCENE` checked obstacles the tree is not asked: bounding all of them in the
compiled pass costs less than the tree's query from Python (0.1-0.15 ms), and the minimum clearance
is then exact at any distance.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import fcl
import numpy as np
from wary.controller.base.checks import check_array
from wary.controller.geometry.clearance import KIND_CODES, horizon_bounds, point_distance, segment_distance
from wary.controller.geometry.shapes import Shape, embed

TIP = 0
SHAFT = 1
PART_NAMES = ("tip", "shaft")
CLEARANCE_RANGE = 0.1  # m: the check's minimum clearance is exact up to this (see the module doc)
SMALL_SCENE = 32  # checked obstacles up to which every one is bounded, without the broad phase's tree


@dataclass(frozen=True)
class ToolModel:
    """The instrument's collision geometry.

    Parameters
    ----------
    tip_radius: radius of the sphere about the tool point, m (a large needle driver's jaws).
    shaft_radius: radius of the shaft capsule, m (the PSM shaft is 8.4 mm across).
    shaft: include the shaft (3-D tasks); planar tasks ignore it whatever this says.
    """

    tip_radius: float = 0.004
    shaft_radius: float = 0.0042
    shaft: bool = True


@dataclass(frozen=True)
class HorizonCheck:
    """The result of checking a planned horizon.

    Parameters
    ----------
    first_collision: index of the first step whose tool touches an inflated geometry, or None.
    collision_obstacle: the obstacle index of that first collision, or None.
    min_clearance: smallest distance from the tool to any inflated geometry, m (<= 0 in collision;
        penetration is reported as 0 distance, so it is never below minus the margin).
    min_step, min_obstacle: where the minimum occurs (-1 with no obstacles).
    min_part: "tip" or "shaft".
    queries: number of exact distances taken (FCL calls, or closed forms where they are exact).
    """

    first_collision: int | None
    collision_obstacle: int | None
    min_clearance: float
    min_step: int
    min_obstacle: int
    min_part: str
    queries: int

    @property
    def collides(self) -> bool:
        return self.first_collision is not None


def fcl_geometry(shape: Shape) -> fcl.CollisionGeometry:
    """The FCL geometry of a shape in its own frame (primitives as primitives, meshes as BVH)."""
    r, h = float(shape.dims[0]), float(shape.dims[1])
    if shape.kind == "sphere":
        return fcl.Sphere(r)
    if shape.kind == "box":
        return fcl.Box(*(2.0 * shape.dims))
    if shape.kind == "cylinder":
        return fcl.Cylinder(r, 2.0 * h)
    if shape.kind == "capsule":
        return fcl.Capsule(r, 2.0 * h)
    model = fcl.BVHModel()
    model.beginModel(len(shape.vertices), len(shape.faces))
    model.addSubModel(np.asarray(shape.vertices, float), np.asarray(shape.faces, np.int64))
    model.endModel()
    return model


def _rotation_z_to(u: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) taking the z axis to the unit vector u (3,) (Rodrigues about z x u)."""
    x, y, c = float(u[0]), float(u[1]), float(u[2])
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    f = 1.0 / (1.0 + c)  # k = z x u = (-y, x, 0); R = I + [k]x + [k]x^2 / (1 + c)
    return np.array([[1.0 - f * x * x, -f * x * y, x],
                     [-f * x * y, 1.0 - f * y * y, y],
                     [-x, -y, 1.0 - f * (x * x + y * y)]])


def _exact_in_closed_form(shape: Shape) -> bool:
    """True when :mod:`.clearance` answers the tool's distance to ``shape`` exactly (an axis-aligned sphere,
    box, cylinder or capsule): the tip's in closed form, the shaft's by a convex search to ~1e-11 m."""
    return shape.rotation is None and shape.kind != "mesh"


class CollisionWorld:
    """FCL objects for a set of obstacles and the tool; check planned horizons against them.

    Parameters
    ----------
    shapes: each obstacle's geometry (n).
    margins: (n,) safety margins, m.
    tool: the tool's collision geometry.
    dim: 2 (planar: tip only) or 3.
    checked: (n,) bool, which obstacles :meth:`check` considers (default all); the others are
        objects the task is meant to touch (class ``collision_check: false``). :meth:`clearance`
        answers for every obstacle.
    clearance_range: m, how far :meth:`check`'s minimum clearance is exact (the broad phase's padding).
    """

    def __init__(self, shapes: list[Shape], margins: np.ndarray, tool: ToolModel = ToolModel(), dim: int = 3,
                 checked: np.ndarray | None = None, clearance_range: float = CLEARANCE_RANGE):
        self.shapes = list(shapes)
        self.margins = check_array("margins", margins, (len(self.shapes),))
        n_shapes = len(self.shapes)
        self.checked = np.ones(n_shapes, bool) if checked is None else np.asarray(checked, bool).reshape(n_shapes)
        self.tool = tool
        self.dim = dim
        self.use_shaft = tool.shaft and dim == 3
        self.clearance_range = float(clearance_range)
        self._objects = [fcl.CollisionObject(fcl_geometry(s), fcl.Transform()) for s in self.shapes]
        self._normals = [s.face_normals if s.kind == "mesh" else None for s in self.shapes]
        self._tip = fcl.CollisionObject(fcl.Sphere(tool.tip_radius), fcl.Transform())
        self._request = fcl.DistanceRequest(enable_nearest_points=True)
        n = len(self.shapes)
        self._centres = np.array([s.centre for s in self.shapes], float).reshape(n, 3)
        self._kinds = np.array([KIND_CODES[s.bound_kind] for s in self.shapes], np.int64)
        self._dims = np.array([s.dims for s in self.shapes], float).reshape(n, 3)
        self._radius = np.array([s.bounding_radius for s in self.shapes], float)
        self._half = np.array([s.half_extents for s in self.shapes], float).reshape(n, 3)
        # per part, per obstacle: answered in closed form (exact) instead of by FCL
        self._closed = [_exact_in_closed_form(s) for s in self.shapes]
        self._checked_rows = np.flatnonzero(self.checked).astype(np.int64)
        self._broad: fcl.DynamicAABBTreeCollisionManager | None = None
        self._spheres: list[fcl.CollisionObject] = []

    def _broad_phase(self) -> fcl.DynamicAABBTreeCollisionManager:
        """The AABB tree over the checked obstacles' inflated bounding spheres (built on first use)."""
        if self._broad is None:
            self._spheres = [fcl.CollisionObject(fcl.Sphere(float(self._radius[o] + self.margins[o])),
                                                 fcl.Transform(self._centres[o].copy()))
                             for o in range(len(self.shapes))]
            self._broad = fcl.DynamicAABBTreeCollisionManager()
            checked = [self._spheres[o] for o in np.flatnonzero(self.checked)]
            if checked:
                self._broad.registerObjects(checked)
            self._broad.setup()
            self._where: dict[tuple[float, float, float], list[int]] = {}
            for o in np.flatnonzero(self.checked):
                self._where.setdefault(tuple(self._centres[o]), []).append(int(o))
        return self._broad

    def near(self, P: np.ndarray) -> np.ndarray:
        """Indices (sorted) of the checked obstacles whose inflated bounding sphere overlaps the box of
        the tool at positions ``P`` (m, 3), m (see the module doc's broad phase)."""
        broad = self._broad_phase()
        if not self._where:
            return np.zeros(0, np.int64)
        pad = float(self.tool.tip_radius) + self.clearance_range
        lo, hi = P.min(axis=0) - pad, P.max(axis=0) + pad
        if self.use_shaft:
            pad = float(self.tool.shaft_radius) + self.clearance_range
            lo, hi = np.minimum(lo, -pad), np.maximum(hi, pad)
        box = fcl.CollisionObject(fcl.Box(*np.maximum(hi - lo, 1e-9)), fcl.Transform(0.5 * (lo + hi)))
        hits: list = []
        # python-fcl hands the callback new wrappers of the tree's objects: they are told apart by
        # their translation (the obstacle's centre), and the callback does no narrow phase
        broad.collide(box, hits, _collect)
        found = set()
        for a, b in hits:
            for obj in (a, b):
                found.update(self._where.get(tuple(obj.getTranslation()), ()))
        return np.array(sorted(found), np.int64)

    def move(self, o: int, centre: np.ndarray) -> None:
        """Move obstacle o's centre to ``centre`` (3,), m; its FCL object stays as it is (own frame)."""
        self._centres[o] = check_array("centre", centre, (3,))
        self.shapes[o] = replace(self.shapes[o], centre=self._centres[o].copy())
        self._broad = None  # the tree is built again at the next check

    def lower_bounds(self, P: np.ndarray) -> np.ndarray:
        """Lower bounds (parts, m, n) on each part's clearance at tool positions P (m, 3), m."""
        out = np.empty((2 if self.use_shaft else 1, P.shape[0], len(self.shapes)))
        horizon_bounds(
            np.ascontiguousarray(P, float), self._centres, self._kinds, self._dims, self._half, self._radius,
            self.margins, float(self.tool.tip_radius), float(self.tool.shaft_radius), self.use_shaft, out,
        )
        return out

    def clearance(self, part: int, p: np.ndarray, o: int) -> float:
        """Exact clearance (m) of one tool part at tool position p (3,) from obstacle o's inflated geometry."""
        shape = self.shapes[o]
        if self._closed[o]:
            return self._closed_form(part, p, o)
        R = shape.rotation  # None: the obstacle's axes are the base frame's
        local = shape.to_local(p)
        if part == TIP:
            self._tip.setTranslation(local)
            tool = self._tip
        else:
            length = float(np.linalg.norm(p))
            if length < 1e-9:
                return np.inf
            u = p / length
            turn = _rotation_z_to(u) if R is None else R.T @ _rotation_z_to(u)
            tool = fcl.CollisionObject(fcl.Capsule(self.tool.shaft_radius, length),
                                       fcl.Transform(turn, shape.to_local(0.5 * p)))
        result = fcl.DistanceResult()
        d = fcl.distance(self._objects[o], tool, self._request, result)
        d = max(float(d), 0.0)
        normals = self._normals[o]
        if part == TIP and normals is not None and d > 0.0 and result.b1 >= 0:
            # A triangle soup has no inside: a tip centre behind its nearest face is inside the mesh.
            if float((local - np.asarray(result.nearest_points[0])) @ normals[result.b1]) < 0.0:
                d = 0.0
        return d - float(self.margins[o])

    def _closed_form(self, part: int, p: np.ndarray, o: int) -> float:
        """The clearance (m) of ``part`` at tool position p (3,) from obstacle o where :mod:`.clearance` has it
        exactly (:func:`_exact_in_closed_form`): the distance of the part's core (the tip's point, the shaft's
        segment from the RCM) to the bare shape, less the part's radius (penetration counts as zero), less the
        margin."""
        q = p - self._centres[o]
        kind, dims, half, radius = self._kinds[o], self._dims[o], self._half[o], self._radius[o]
        if part == TIP:
            core = point_distance(kind, dims, half, radius, q[0], q[1], q[2])
            tool_radius = self.tool.tip_radius
        else:
            core = segment_distance(kind, dims, half, radius, -self._centres[o], q)
            tool_radius = self.tool.shaft_radius
        return max(float(core) - float(tool_radius), 0.0) - float(self.margins[o])

    def check(self, positions: np.ndarray) -> HorizonCheck:
        """Check a planned horizon of tool positions (H+1, d), m: first colliding step and minimum clearance."""
        P = embed(check_array("positions", positions, (None, self.dim)))
        near = self._checked_rows if self._checked_rows.shape[0] <= SMALL_SCENE else self.near(P)
        if near.shape[0] == 0:
            return HorizonCheck(None, None, np.inf, -1, -1, "tip", 0)
        lb = self._bounds(P, near)
        flat = lb.ravel()
        order = np.argsort(flat, kind="stable")
        # Penetration counts as zero distance, so no pair's clearance is below minus its margin.
        floor = -np.broadcast_to(self.margins[near], lb.shape).ravel()
        exact: dict[int, float] = {}
        best, best_idx = np.inf, int(order[0])
        for idx in order:
            idx = int(idx)
            if flat[idx] >= best:
                break
            if floor[idx] >= best:
                continue
            part, step, o = np.unravel_index(idx, lb.shape)
            val = self.clearance(int(part), P[step], int(near[o]))
            exact[idx] = val
            if val < best:
                best, best_idx = val, idx
        first = None
        first_o = None
        if best <= 0.0:
            # Pairs whose bound allows contact, in step order: the first one in contact is the
            # first colliding step (branch and bound skipped those with bounds above best).
            candidates = np.flatnonzero(flat <= 0.0)
            steps = np.unravel_index(candidates, lb.shape)[1]
            for idx in candidates[np.argsort(steps, kind="stable")]:
                idx = int(idx)
                part, step, o = np.unravel_index(idx, lb.shape)
                if idx not in exact:
                    exact[idx] = self.clearance(int(part), P[step], int(near[o]))
                if exact[idx] <= 0.0:
                    first, first_o = int(step), int(near[o])
                    break
        part, step, o = np.unravel_index(best_idx, lb.shape)
        if not np.isfinite(best):
            best = float(flat[best_idx])
        if not np.isfinite(best):  # nothing is checked
            return HorizonCheck(None, None, np.inf, -1, -1, "tip", len(exact))
        return HorizonCheck(first, first_o, float(best), int(step), int(near[o]), PART_NAMES[int(part)], len(exact))

    def _bounds(self, P: np.ndarray, near: np.ndarray) -> np.ndarray:
        """Lower bounds (parts, m, k) of the obstacles ``near`` (k,) at tool positions P (m, 3), m."""
        out = np.empty((2 if self.use_shaft else 1, P.shape[0], near.shape[0]))
        horizon_bounds(
            np.ascontiguousarray(P, float), self._centres[near], self._kinds[near], self._dims[near], self._half[near],
            self._radius[near], self.margins[near], float(self.tool.tip_radius), float(self.tool.shaft_radius),
            self.use_shaft, out,
        )
        return out


def _collect(a, b, hits: list) -> bool:
    """The broad phase's callback: note the pair, go on (no narrow phase)."""
    hits.append((a, b))
    return False
