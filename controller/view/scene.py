"""What the view shows, from what it received: the scene's entities and which of them changed (pure, no I/O).

Entity ids: ``instrument`` (the shaft from the RCM, the origin of ``PSM1_base``, to the tip, and
the tip's sphere), ``obstacle/<id>`` (per obstacle: its class's geometry in the class's colour,
the keep-out zone, that geometry grown by the class's safety margin, translucent, and a label),
``plan`` (the controller's latest ``controller/plan``), ``nominal`` (the motion's
``controller/nominal``) and ``trail`` (where the tip was in the last ``trail_seconds``).

Obstacles are resolved in the view's class catalogue (the model's, given ``--model``, else the
built-ins and plugins): the class decides the geometry, the safety margin and the colour, as in
the controller (:mod:`wary.controller.obstacles.terms`). An obstacle's id is its tracking id, else
``<label>#<index>``, as the controller names it in ``controller/status``, whose clearances the
labels show. A mesh's keep-out zone is not drawn (growing a mesh is not a scaling); a box's is
drawn as a box grown by the margin on every side (the true zone has rounded edges).

Every ``take_update`` says what changed since the last one, so that the output sends only that,
and everything every ``refresh`` seconds (a viewer that connects later, or an MCAP file opened
at any time, shows the whole scene within that time). A plan older than ``PLAN_EXPIRES`` is taken
off the scene: the controller publishes none while it holds, pauses or is stopped.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from wary.controller.geometry.collision import ToolModel
from wary.controller.geometry.shapes import Shape
from wary.controller.view import colours
from wary.controller.view.entities import CUBE, CYLINDER, LINE, SPHERE, TEXT, TRIANGLES, Entity, Primitive
from wary.controller.wire.codec import Detection, TimedPath

PLAN_EXPIRES = 0.5  # s without a new plan: the plan is taken off the scene
TRAIL_PERIOD = 0.04  # s between two trail points at least (the trail is sent again with each: 25 Hz at most)
TRAIL_STEP = 2e-4  # m the tip moves before the trail gets a point ...
TRAIL_STILL = 0.5  # s ... or this long while it is still (so that old points age out)
LABEL_HEIGHT = 0.01  # m above an obstacle's top
TOOL = ToolModel()  # the controller's tool: tip sphere and shaft


@dataclass(frozen=True)
class ViewObstacle:
    """One obstacle as the view draws it.

    Parameters
    ----------
    id: its id (tracking id, else ``label#index``). label: as perceived. cls: the class it resolves to.
    shape: its geometry in ``PSM1_base`` (centred on the detection). margin: the class's safety margin, m.
    """

    id: str
    label: str
    cls: str
    shape: Shape
    margin: float

    @property
    def position(self) -> np.ndarray:
        return self.shape.centre


def resolve_obstacles(detections: Sequence[Detection], catalogue) -> list[ViewObstacle]:
    """Detections (``PSM1_base``) -> obstacles with their class's geometry and margin; all-zero sizes mean none."""
    out = []
    for i, d in enumerate(detections):
        entry = catalogue.resolve(d.class_id)
        size = np.array(d.size, float)
        shape = entry.shape(np.array(d.position, float), size if np.all(size > 0) else None)
        out.append(ViewObstacle(d.id or f"{d.class_id}#{i}", d.class_id, entry.name, shape,
                                float(entry.spec.safety_margin)))
    return out


# ---------------------------------------------------------------------------------------------- primitives


def shape_primitives(shape: Shape, colour, grow: float = 0.0) -> list[Primitive]:
    """The primitives that draw ``shape`` grown by ``grow`` m on every side (a mesh only ungrown: else [])."""
    c, r, h = shape.centre, float(shape.dims[0]) + grow, float(shape.dims[1]) + grow
    if shape.kind == "sphere":
        return [Primitive(SPHERE, colour, c, np.full(3, 2 * r))]
    if shape.kind == "box":
        return [Primitive(CUBE, colour, c, 2 * (shape.dims + grow))]
    if shape.kind == "cylinder":
        return [Primitive(CYLINDER, colour, c, [2 * r, 2 * r, 2 * h])]
    if shape.kind == "capsule":
        half = float(shape.dims[1])
        return [Primitive(CYLINDER, colour, c, [2 * r, 2 * r, 2 * half]),
                *(Primitive(SPHERE, colour, c + np.array([0.0, 0.0, s * half]), np.full(3, 2 * r)) for s in (-1, 1))]
    if grow > 0:
        return []
    return [Primitive(TRIANGLES, colour, points=shape.vertices[shape.faces].reshape(-1, 3) + c)]


def obstacle_entity(o: ViewObstacle, clearance: float | None = None) -> Entity:
    """``obstacle/<id>``: geometry, keep-out zone and a label (``clearance``, m, from the controller's status)."""
    solid = shape_primitives(o.shape, colours.class_colour(o.cls, colours.SOLID_ALPHA))
    zone = shape_primitives(o.shape, colours.class_colour(o.cls, colours.KEEP_OUT_ALPHA), o.margin) if o.margin > 0 \
        else []
    text = f"{o.id} [{o.cls}]" if o.cls == o.label else f"{o.id} [{o.label} -> {o.cls}]"
    if clearance is not None:
        text += f"  {1000 * clearance:.0f} mm"
    top = o.shape.centre + np.array([0.0, 0.0, float(o.shape.half_extents[2]) + o.margin + LABEL_HEIGHT])
    meta = {"id": o.id, "label": o.label, "class": o.cls, "margin_m": f"{o.margin:.6g}", "shape": o.shape.kind}
    if clearance is not None:
        meta["clearance_m"] = f"{clearance:.6g}"
    return Entity(f"obstacle/{o.id}", (*solid, *zone, Primitive(TEXT, colours.TEXT, top, text=text)), meta)


def instrument_entity(tip: np.ndarray, tool: ToolModel = TOOL, rcm: np.ndarray | None = None) -> Entity:
    """``instrument``: the shaft (a line as thick as the shaft) from the RCM to the tip, and the tip's sphere."""
    rcm = np.zeros(3) if rcm is None else np.asarray(rcm, float)
    tip = np.asarray(tip, float)
    shaft = Primitive(LINE, colours.INSTRUMENT, points=np.stack([rcm, tip]), thickness=2 * tool.shaft_radius)
    sphere = Primitive(SPHERE, colours.INSTRUMENT, tip, np.full(3, 2 * tool.tip_radius))
    return Entity("instrument", (shaft, sphere), {"tip": " ".join(f"{v:.6g}" for v in tip)})


def path_entity(entity_id: str, points: np.ndarray, colour, width: float, metadata: dict[str, str] | None = None
                ) -> Entity:
    """A line strip through ``points`` (n, 3) m, ``width`` m wide."""
    return Entity(entity_id, (Primitive(LINE, colour, points=points, thickness=width),), dict(metadata or {}))


# ---------------------------------------------------------------------------------------------- the state


class ViewState:
    """The latest of everything the view received, and which entities changed since the last update.

    Parameters
    ----------
    catalogue: the class catalogue obstacles are resolved in.
    trail_seconds: how long the trail is, s.
    refresh: s between two updates that carry every entity.
    tool: the instrument's dimensions.
    """

    def __init__(self, catalogue, trail_seconds: float = 5.0, refresh: float = 2.0, tool: ToolModel = TOOL):
        self.catalogue = catalogue
        self.trail_seconds = float(trail_seconds)
        self.refresh = float(refresh)
        self.tool = tool
        self.tip: np.ndarray | None = None
        self.obstacles: list[ViewObstacle] = []
        self.clearances: dict[str, float] = {}
        self.plan: TimedPath | None = None
        self.plan_at = -np.inf
        self.nominal: TimedPath | None = None
        self.trail: deque[tuple[float, np.ndarray]] = deque()
        self._dirty: set[str] = set()
        self._gone: set[str] = set()
        self._next_full = -np.inf

    # -------------------------------------------------------------------------------- inputs

    def on_pose(self, position: np.ndarray, now: float) -> None:
        """The tip at ``position`` (3,) m, received at ``now`` (s, the view's clock)."""
        p = np.asarray(position, float)
        self.tip = p
        self._dirty.add("instrument")
        last = self.trail[-1] if self.trail else None
        if last is None or (now - last[0] >= TRAIL_PERIOD and (np.linalg.norm(p - last[1]) >= TRAIL_STEP
                                                               or now - last[0] >= TRAIL_STILL)):
            self.trail.append((now, p))
            self._dirty.add("trail")

    def on_obstacles(self, obstacles: Sequence[ViewObstacle]) -> bool:
        """A new obstacle list; True when anything the view draws changed."""
        old = {o.id: o for o in self.obstacles}
        new = {o.id: o for o in obstacles}
        changed = [i for i, o in new.items() if i not in old or not _same_obstacle(old[i], o)]
        gone = [i for i in old if i not in new]
        self.obstacles = list(obstacles)
        self._dirty.update(f"obstacle/{i}" for i in changed)
        self._gone.update(f"obstacle/{i}" for i in gone)
        self._gone.difference_update(f"obstacle/{i}" for i in new)
        return bool(changed or gone)

    def on_status(self, doc: dict) -> None:
        """The controller's status: each obstacle's clearance (shown in its label when it changed by 1 mm)."""
        for o in doc.get("obstacles") or ():
            if not isinstance(o, dict) or not isinstance(o.get("id"), str):
                continue
            c = o.get("clearance_m")
            if not isinstance(c, int | float) or isinstance(c, bool):
                continue
            old = self.clearances.get(o["id"])
            if old is None or abs(old - c) >= 1e-3:
                self.clearances[o["id"]] = float(c)
                self._dirty.add(f"obstacle/{o['id']}")

    def on_plan(self, plan: TimedPath, now: float) -> None:
        self.plan, self.plan_at = plan, now
        self._dirty.add("plan")
        self._gone.discard("plan")

    def on_nominal(self, nominal: TimedPath) -> None:
        self.nominal = nominal
        self._dirty.add("nominal")

    def expire(self, now: float) -> None:
        """Age the trail and the plan at ``now`` (s)."""
        while self.trail and now - self.trail[0][0] > self.trail_seconds:
            self.trail.popleft()
            self._dirty.add("trail")
        if self.plan is not None and now - self.plan_at > PLAN_EXPIRES:
            self.plan = None
            self._dirty.discard("plan")
            self._gone.add("plan")

    # -------------------------------------------------------------------------------- output

    def ids(self) -> list[str]:
        """The ids of every entity the scene holds now."""
        out = ["instrument"] if self.tip is not None else []
        out += [f"obstacle/{o.id}" for o in self.obstacles]
        out += [i for i, x in (("plan", self.plan), ("nominal", self.nominal)) if x is not None]
        return out + (["trail"] if len(self.trail) >= 2 else [])

    def entity(self, entity_id: str) -> Entity:
        """The entity ``entity_id`` (one of :meth:`ids`) as it is now."""
        if entity_id == "instrument":
            return instrument_entity(self.tip, self.tool)
        if entity_id.startswith("obstacle/"):
            o = next(o for o in self.obstacles if f"obstacle/{o.id}" == entity_id)
            return obstacle_entity(o, self.clearances.get(o.id))
        if entity_id == "plan":
            return path_entity("plan", self.plan.positions, colours.PLAN, 0.002, {
                "stamp": repr(float(self.plan.stamp)), "points": str(len(self.plan.positions)),
                "dt_s": f"{_step(self.plan):.6g}"})
        if entity_id == "nominal":
            n = self.nominal
            return path_entity("nominal", n.positions, colours.NOMINAL, 0.003, {
                "stamp": repr(float(n.stamp)), "points": str(len(n.positions)),
                "duration_s": f"{float(n.stamps[-1] - n.stamps[0]) if len(n.stamps) else 0.0:.6g}"})
        return path_entity("trail", np.array([p for _, p in self.trail]), colours.TRAIL, 0.0015,
                           {"seconds": f"{self.trail_seconds:g}"})

    def entities(self) -> dict[str, Entity]:
        """Every entity the scene holds now, by id."""
        return {i: self.entity(i) for i in self.ids()}

    def take_update(self, now: float) -> tuple[list[Entity], list[str]]:
        """The entities that changed since the last call (all of them every ``refresh`` s) and the ids deleted."""
        ids = self.ids()
        if now >= self._next_full:
            self._next_full = now + self.refresh
            changed = [self.entity(i) for i in ids]
        else:
            held = set(ids)
            changed = [self.entity(i) for i in sorted(self._dirty) if i in held]
        gone = sorted(self._gone - set(ids))
        self._dirty.clear()
        self._gone.clear()
        return changed, gone


def _same_obstacle(a: ViewObstacle, b: ViewObstacle) -> bool:
    return (a.label == b.label and a.cls == b.cls and a.shape.kind == b.shape.kind and a.margin == b.margin
            and np.allclose(a.shape.centre, b.shape.centre, atol=1e-5) and np.allclose(a.shape.dims, b.shape.dims))


def _step(path: TimedPath) -> float:
    return float(path.stamps[1] - path.stamps[0]) if len(path.stamps) > 1 else 0.0
