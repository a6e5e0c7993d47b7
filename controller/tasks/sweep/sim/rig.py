"""The sweeping task's bodies in PyBullet: the brush on the tool, the pan, loose objects and their touches.

:class:`SweepRig` is the world rig (:class:`wary.sim.rigs.WorldRig`) of a sweep scene's
:class:`~wary.sim.world.World` (its layout from :mod:`.layout`). Every physics step it:

* keeps the brush level: the brush is welded to the tool-tip link by a fixed constraint (so the
  push of the bristles reaches the arm's joints), whose frame follows the tip's orientation so that
  the brush stays square to the base frame, as a wrist holding the brush level would;
* applies each loose object's weight (the world has no gravity: the arm is gravity-compensated);
* after the step, counts for each loose object the things it touches (:meth:`report`).
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
from wary.controller.tasks.sweep.sim.layout import PAN, in_pan, pan_region
from wary.controller.tasks.sweep.wire import Placement
from wary.sim.layout import obstacle_id
from wary.sim.rigs import WorldRig

GRAVITY = 9.81  # m/s^2
BRUSH_MAX_FORCE = 50.0  # N, the weld between the tool tip and the brush
PLACE_LIFT = 1e-4  # m: placed objects start this far above the table
# PyBullet's contact-solver iterations per step (its default is 50). The sweep world's step took 478 us
# on average with 50 and 301 us with 20 (brush on the table, this 2-core machine), and at 50 the
# simulator fell behind real time several times a second beside the controller.
SOLVER_ITERATIONS = 20


def _yaw_quaternion(yaw: float) -> list[float]:
    return [0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)]


class SweepRig(WorldRig):
    """The brush, the loose objects' weights and touch counters of a :class:`~wary.sim.world.World`.

    Parameters
    ----------
    world: the world; its table, walls, fixtures and obstacles are built already.
    """

    def __init__(self, world):
        p, cid = world._p, world.cid
        self._p, self.cid, self.world = p, cid, world
        p.setPhysicsEngineParameter(numSolverIterations=SOLVER_ITERATIONS, physicsClientId=cid)
        layout = world.layout
        self.layout = layout
        self.brush: int | None = None
        self.constraint: int | None = None
        self.brush_spec = layout.extra
        if self.brush_spec is not None:
            self._build_brush(self.brush_spec)
        self.loose = [i for i, ob in enumerate(layout.obstacles) if ob.mass > 0]
        self.ids = [obstacle_id(ob.class_name, i) for i, ob in enumerate(layout.obstacles)]
        self.names: dict[int, str] = {world.arm: "arm"}
        if self.brush is not None:
            self.names[self.brush] = "brush"
        for b in world.fixture_bodies:
            self.names[b] = PAN
        for b in world.wall_bodies:
            self.names[b] = "wall"
        for i, b in enumerate(world.obstacle_bodies):
            self.names[b] = self.ids[i]
        self.touches: dict[int, Counter] = {i: Counter() for i in self.loose}
        self.placement = 0
        self.pan = pan_region(layout)
        t = layout.table
        self.table_top = float(t.center[2] + t.extents[2] / 2)

    # ------------------------------------------------------------------------------ building

    def _tip_orientation(self):
        return self._p.getLinkState(self.world.arm, self.world.tip_link, computeForwardKinematics=True,
                                    physicsClientId=self.cid)[5]

    def _build_brush(self, spec) -> None:
        p, cid, w = self._p, self.cid, self.world
        parts = spec.parts()
        halves = [(e / 2).tolist() for _, e, _ in parts]
        frames = [c.tolist() for c, _, _ in parts]
        turns = [[0.0, 0.0, math.sin(y / 2), math.cos(y / 2)] for _, _, y in parts]
        col = p.createCollisionShapeArray([p.GEOM_BOX] * len(parts), halfExtents=halves, collisionFramePositions=frames,
                                          collisionFrameOrientations=turns, physicsClientId=cid)
        vis = p.createVisualShapeArray([p.GEOM_BOX] * len(parts), halfExtents=halves, visualFramePositions=frames,
                                       visualFrameOrientations=turns, rgbaColors=[[0.95, 0.8, 0.25, 1.0]] * len(parts),
                                       physicsClientId=cid)
        tip = p.getLinkState(w.arm, w.tip_link, computeForwardKinematics=True, physicsClientId=cid)[4]
        centre = (np.asarray(tip) + spec.offset).tolist()
        self.brush = p.createMultiBody(spec.mass, col, vis, centre, [0, 0, 0, 1], physicsClientId=cid)
        p.changeDynamics(self.brush, -1, lateralFriction=spec.friction, contactStiffness=spec.stiffness,
                         contactDamping=spec.damping, physicsClientId=cid)
        for j in range(-1, p.getNumJoints(w.arm, physicsClientId=cid)):
            p.setCollisionFilterPair(w.arm, self.brush, j, -1, 0, physicsClientId=cid)
        self.constraint = p.createConstraint(
            w.arm, w.tip_link, self.brush, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
            (-np.asarray(spec.offset)).tolist(), childFrameOrientation=self._tip_orientation(), physicsClientId=cid)
        p.changeConstraint(self.constraint, maxForce=BRUSH_MAX_FORCE, physicsClientId=cid)

    def reset(self) -> None:
        """Put the brush back under the tool tip at rest (after the arm's joints were teleported)."""
        if self.brush is None:
            return
        p, w = self._p, self.world
        tip = p.getLinkState(w.arm, w.tip_link, computeForwardKinematics=True, physicsClientId=self.cid)[4]
        p.resetBasePositionAndOrientation(self.brush, (np.asarray(tip) + self.brush_spec.offset).tolist(),
                                          [0, 0, 0, 1], physicsClientId=self.cid)
        p.resetBaseVelocity(self.brush, [0, 0, 0], [0, 0, 0], physicsClientId=self.cid)

    # ------------------------------------------------------------------------------ stepping

    def before_step(self) -> None:
        """Keep the brush level and apply the loose objects' weights (call before each physics step)."""
        p, cid = self._p, self.cid
        if self.constraint is not None:
            p.changeConstraint(self.constraint, jointChildFrameOrientation=self._tip_orientation(),
                               maxForce=BRUSH_MAX_FORCE, physicsClientId=cid)
        for i in self.loose:
            body = self.world.obstacle_bodies[i]
            pos, _ = p.getBasePositionAndOrientation(body, physicsClientId=cid)
            weight = -self.layout.obstacles[i].mass * GRAVITY
            p.applyExternalForce(body, -1, [0.0, 0.0, weight], pos, p.WORLD_FRAME, physicsClientId=cid)

    def after_step(self) -> None:
        """Count what each loose object touches in this step (call after each physics step)."""
        p, cid = self._p, self.cid
        for i in self.loose:
            seen = set()
            for c in p.getContactPoints(bodyA=self.world.obstacle_bodies[i], physicsClientId=cid):
                name = self.names.get(c[2])
                if name is not None:
                    seen.add(name)
            if seen:
                self.touches[i].update(seen)

    # ------------------------------------------------------------------------------ placing and reports

    def place(self, seq: int, placements: list[Placement]) -> None:
        """Put loose objects at rest on the table (see :mod:`~wary.controller.tasks.sweep.wire`), reset the counters."""
        p, cid = self._p, self.cid
        for pl in placements:
            ob = self.layout.obstacles[pl.index]
            z = self.table_top + float(ob.size[2]) / 2 + PLACE_LIFT
            body = self.world.obstacle_bodies[pl.index]
            p.resetBasePositionAndOrientation(body, [float(pl.xy[0]), float(pl.xy[1]), z], _yaw_quaternion(pl.yaw),
                                              physicsClientId=cid)
            p.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=cid)
        for c in self.touches.values():
            c.clear()
        self.placement = int(seq)

    def pose(self, index: int) -> tuple[np.ndarray, float, float]:
        """Obstacle ``index``'s position (3,) m, yaw rad and speed m/s (static ones from the layout)."""
        if index not in self.touches:
            return np.asarray(self.layout.obstacles[index].position, float), 0.0, 0.0
        p, cid = self._p, self.cid
        body = self.world.obstacle_bodies[index]
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=cid)
        vel, _ = p.getBaseVelocity(body, physicsClientId=cid)
        yaw = p.getEulerFromQuaternion(orn)[2]
        return np.array(pos), float(yaw), float(np.linalg.norm(vel))

    def moving_bodies(self) -> list[int]:
        """The brush and the loose objects (a ``--gui`` copy mirrors their poses)."""
        return ([self.brush] if self.brush is not None else []) + [self.world.obstacle_bodies[i] for i in self.loose]

    def positions(self) -> np.ndarray:
        """Current positions (n, 3) m of every obstacle."""
        return np.array([self.pose(i)[0] for i in range(len(self.layout.obstacles))]).reshape(-1, 3)

    def report(self, sim_time: float) -> dict:
        """The ``<arm>/sim/objects`` document (see :mod:`wary.controller.tasks.sweep.wire`)."""
        objects = []
        for i in self.loose:
            ob = self.layout.obstacles[i]
            pos, yaw, speed = self.pose(i)
            lo = self._p.getAABB(self.world.obstacle_bodies[i], physicsClientId=self.cid)[0]
            objects.append({
                "id": self.ids[i], "class": ob.class_name,
                "position": [round(float(v), 6) for v in pos], "yaw": round(yaw, 4), "speed": round(speed, 5),
                "in_pan": in_pan(pos, float(lo[2]), self.pan), "touches": dict(self.touches[i]),
            })
        doc: dict = {"sim_time": round(sim_time, 4), "placement": self.placement, "objects": objects}
        if self.pan is not None:
            lo, hi, floor = self.pan
            doc["pan"] = {"lower": lo.round(6).tolist(), "upper": hi.round(6).tolist(), "floor_z": round(floor, 6)}
        return doc
