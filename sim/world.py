"""The PyBullet world: the PSM, the table, walls and obstacles, stepped at 1 kHz.

No module-level client: each :class:`World` owns its own PyBullet connection (DIRECT by
default, GUI on request), so several can coexist in one process (tests do that). The world
frame is ``PSM1_base``. Gravity is off: the real arm is gravity-compensated and everything
else is static. The joints follow their targets with PyBullet's position servo (a
constraint-based PD with effort limits), so a contact can push the arm off its target.

A layout that names a simulator rig (:mod:`wary.sim.rigs`, a task's own bodies and physics) gets
that rig's :class:`~wary.sim.rigs.WorldRig` (``World.rig``), called around every physics step.
Obstacles with a mass are loose bodies: the rig gives them their weight and says where they are.
"""

from __future__ import annotations

import math
from importlib import resources

import numpy as np
from wary.sim import kinematics as kin
from wary.sim.layout import Box, BoxBody, Capsule, Cylinder, Geometry, Mesh, PlacedObstacle, SceneLayout, Sphere
from wary.sim.rigs import RIGS, WorldRig

TIME_STEP = 1e-3  # s
URDF_RESOURCE = ("urdf", "psm.urdf")
POSITION_GAIN = 0.3  # PyBullet position-servo gains (dimensionless, per step)
VELOCITY_GAIN = 1.0
EFFORT = np.array([20.0, 20.0, 50.0, 2.0, 2.0, 2.0])  # N m or N


def urdf_path() -> str:
    """Filesystem path of the shipped PSM URDF."""
    return str(resources.files("wary.sim").joinpath(*URDF_RESOURCE))


def _yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


class World:
    """A PyBullet simulation of the PSM in a scene.

    Parameters
    ----------
    layout: the scene's bodies in ``PSM1_base`` (``sim.layout.layout_scene``), or None for none.
    gui: open a PyBullet GUI window instead of the headless DIRECT mode.
    time_step: physics step, s.
    q0: (6,) initial joints; default ``kinematics.HOME_JOINTS``.
    """

    def __init__(
        self,
        layout: SceneLayout | None = None,
        *,
        gui: bool = False,
        time_step: float = TIME_STEP,
        q0: np.ndarray | None = None,
    ):
        import pybullet as p

        self._p = p
        self.gui = gui
        self.time_step = float(time_step)
        self.cid = p.connect(p.GUI if gui else p.DIRECT)
        if self.cid < 0:
            raise RuntimeError(
                "cannot connect to PyBullet" + (" (GUI needs a display)" if gui else "")
            )
        self.layout = layout
        self.obstacle_bodies: list[int] = []
        self.wall_bodies: list[int] = []
        self.fixture_bodies: list[int] = []
        self.table_body: int | None = None
        self.rig: WorldRig | None = None
        try:
            p.setTimeStep(self.time_step, physicsClientId=self.cid)
            p.setGravity(0.0, 0.0, 0.0, physicsClientId=self.cid)
            self.arm = p.loadURDF(
                urdf_path(),
                useFixedBase=True,
                flags=p.URDF_USE_INERTIA_FROM_FILE,
                physicsClientId=self.cid,
            )
            names = [
                p.getJointInfo(self.arm, j, physicsClientId=self.cid)[1].decode()
                for j in range(p.getNumJoints(self.arm, physicsClientId=self.cid))
            ]
            self.joint_indices = [names.index(n) for n in kin.JOINT_NAMES]
            self.tip_link = names.index("tool_tip_fixed")
            for j in range(len(names)):
                p.changeDynamics(
                    self.arm,
                    j,
                    linearDamping=0.0,
                    angularDamping=0.0,
                    jointDamping=0.0,
                    physicsClientId=self.cid,
                )
            self.reset_joints(kin.HOME_JOINTS if q0 is None else q0)
            if layout is not None:
                self._build(layout)
            if gui:
                p.configureDebugVisualizer(p.COV_ENABLE_GUI, 0, physicsClientId=self.cid)
                p.resetDebugVisualizerCamera(
                    0.45, 45.0, -30.0, [0.0, 0.0, -0.12], physicsClientId=self.cid
                )
        except BaseException:
            p.disconnect(self.cid)
            raise

    # ---------------------------------------------------------------------------- building

    def _box(self, body: BoxBody, rgba) -> int:
        p = self._p
        half = (np.asarray(body.extents) / 2).tolist()
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=self.cid)
        vis = p.createVisualShape(
            p.GEOM_BOX, halfExtents=half, rgbaColor=rgba, physicsClientId=self.cid
        )
        b = p.createMultiBody(
            0.0,
            col,
            vis,
            np.asarray(body.center).tolist(),
            _yaw_quaternion(body.yaw),
            physicsClientId=self.cid,
        )
        if body.friction is not None:
            p.changeDynamics(b, -1, lateralFriction=body.friction, physicsClientId=self.cid)
        return b

    def _shape(self, geom: Geometry, rgba) -> tuple[int, int]:
        p, cid = self._p, self.cid
        if isinstance(geom, Sphere):
            kw = {"radius": geom.radius}
            return (
                p.createCollisionShape(p.GEOM_SPHERE, physicsClientId=cid, **kw),
                p.createVisualShape(p.GEOM_SPHERE, rgbaColor=rgba, physicsClientId=cid, **kw),
            )
        if isinstance(geom, Box):
            half = [e / 2 for e in geom.extents]
            return (
                p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=cid),
                p.createVisualShape(
                    p.GEOM_BOX, halfExtents=half, rgbaColor=rgba, physicsClientId=cid
                ),
            )
        if isinstance(geom, Cylinder | Capsule):
            kind = p.GEOM_CYLINDER if isinstance(geom, Cylinder) else p.GEOM_CAPSULE
            return (
                p.createCollisionShape(
                    kind, radius=geom.radius, height=geom.length, physicsClientId=cid
                ),
                p.createVisualShape(
                    kind,
                    radius=geom.radius,
                    length=geom.length,
                    rgbaColor=rgba,
                    physicsClientId=cid,
                ),
            )
        if isinstance(geom, Mesh):
            scale = [geom.scale] * 3
            return (
                p.createCollisionShape(
                    p.GEOM_MESH, fileName=str(geom.path), meshScale=scale, physicsClientId=cid
                ),
                p.createVisualShape(
                    p.GEOM_MESH,
                    fileName=str(geom.path),
                    meshScale=scale,
                    rgbaColor=rgba,
                    physicsClientId=cid,
                ),
            )
        raise TypeError(f"unknown obstacle geometry {geom!r}")

    def _obstacle(self, ob: PlacedObstacle) -> int:
        rgba = [0.85, 0.3, 0.2, 1.0] if ob.mass <= 0 else [0.2, 0.55, 0.9, 1.0]
        col, vis = self._shape(ob.geometry, rgba)
        b = self._p.createMultiBody(
            float(ob.mass), col, vis, np.asarray(ob.position).tolist(), np.asarray(ob.orientation, float).tolist(),
            physicsClientId=self.cid
        )
        if ob.friction is not None:
            self._p.changeDynamics(b, -1, lateralFriction=ob.friction, physicsClientId=self.cid)
        return b

    def _build(self, layout: SceneLayout) -> None:
        self.table_body = self._box(layout.table, [0.55, 0.45, 0.35, 1.0])
        self.wall_bodies = [self._box(w, [0.9, 0.9, 0.85, 1.0]) for w in layout.walls]
        self.fixture_bodies = [self._box(f, [0.35, 0.4, 0.45, 1.0]) for f in layout.fixtures]
        self.obstacle_bodies = [self._obstacle(ob) for ob in layout.obstacles]
        if layout.rig is not None:
            build = RIGS.get(layout.rig).world
            self.rig = build(self) if build is not None else None

    # ---------------------------------------------------------------------------- state

    def reset_joints(self, q: np.ndarray) -> None:
        """Teleport the joints to ``q`` (6,) at rest and make it the servo target."""
        q = kin.clamp_joints(q)
        for j, v in zip(self.joint_indices, q, strict=True):
            self._p.resetJointState(self.arm, j, float(v), 0.0, physicsClientId=self.cid)
        self.set_joint_targets(q)
        if self.rig is not None:
            self.rig.reset()

    def set_joint_targets(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Servo targets: positions ``q`` (6,) (rad, m) and optional velocities ``qd`` (6,)."""
        qd = np.zeros(kin.N_JOINTS) if qd is None else qd
        self._p.setJointMotorControlArray(
            self.arm,
            self.joint_indices,
            self._p.POSITION_CONTROL,
            targetPositions=np.asarray(q, dtype=float).tolist(),
            targetVelocities=np.asarray(qd, dtype=float).tolist(),
            forces=EFFORT.tolist(),
            positionGains=[POSITION_GAIN] * kin.N_JOINTS,
            velocityGains=[VELOCITY_GAIN] * kin.N_JOINTS,
            physicsClientId=self.cid,
        )

    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Measured joint positions (6,) and velocities (6,)."""
        states = self._p.getJointStates(self.arm, self.joint_indices, physicsClientId=self.cid)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def link_frames(self) -> np.ndarray:
        """World poses (8, 4, 4) of the URDF link frames: base, frames 1..6, tool tip."""
        out = np.empty((8, 4, 4))
        out[0] = np.eye(4)
        links = [*self.joint_indices, self.tip_link]
        states = self._p.getLinkStates(
            self.arm, links, computeForwardKinematics=True, physicsClientId=self.cid
        )
        for i, s in enumerate(states, start=1):
            t = np.eye(4)
            t[:3, :3] = np.array(self._p.getMatrixFromQuaternion(s[5])).reshape(3, 3)
            t[:3, 3] = s[4]
            out[i] = t
        return out

    def step(self, n: int = 1) -> None:
        """Advance the physics ``n`` steps of ``time_step``."""
        rig = self.rig
        for _ in range(n):
            if rig is not None:
                rig.before_step()
            self._p.stepSimulation(physicsClientId=self.cid)
            if rig is not None:
                rig.after_step()

    def body_poses(self) -> list | None:
        """Poses of the bodies that move by themselves (the rig's, e.g. loose objects), for the GUI; None if no rig."""
        if self.rig is None:
            return None
        return [self._p.getBasePositionAndOrientation(b, physicsClientId=self.cid) for b in self.rig.moving_bodies()]

    def set_body_poses(self, poses: list) -> None:
        """Put the bodies of :meth:`body_poses` (same scene) where ``poses`` says (a GUI copy of the world)."""
        if self.rig is None:
            return
        for b, (pos, orn) in zip(self.rig.moving_bodies(), poses, strict=False):
            self._p.resetBasePositionAndOrientation(b, pos, orn, physicsClientId=self.cid)

    def obstacle_positions(self) -> np.ndarray:
        """Where each obstacle is now (n, 3), m: the rig's (loose ones move), else their layout positions."""
        moved = self.rig.positions() if self.rig is not None else None
        if moved is not None:
            return moved
        obs = self.layout.obstacles if self.layout is not None else ()
        return np.array([ob.position for ob in obs], float).reshape(-1, 3)

    def obstacle_contacts(self) -> list[int]:
        """Indices of the obstacles the arm touches after the last step (PyBullet contact points)."""
        p = self._p
        return [i for i, body in enumerate(self.obstacle_bodies)
                if p.getContactPoints(bodyA=self.arm, bodyB=body, physicsClientId=self.cid)]

    def keyboard_events(self) -> dict[int, int]:
        """Keys pressed in the GUI window since the last call ({key code: state flags})."""
        return self._p.getKeyboardEvents(physicsClientId=self.cid) if self.gui else {}

    def close(self) -> None:
        """Disconnect from PyBullet (idempotent)."""
        if self.cid >= 0:
            try:
                self._p.disconnect(self.cid)
            except Exception:
                pass
            self.cid = -1

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
