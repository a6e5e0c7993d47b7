"""``wary sim``'s process: the PyBullet PSM served over Zenoh with the dVRK's keys and messages.

:class:`SimNode` ties together one concept per module: the world (:mod:`.world`) and the arm's
behaviour (:mod:`.arm`); the inbox of decoded commands with its Zenoh callbacks and drop counters
(:mod:`.inbox`); the publishers (:mod:`.publishers`); the diagnostics document on
``<arm>/sim/status`` (:mod:`.diagnostics`); the paced loop on the main thread (:mod:`.loop`):
physics at 1 kHz, ``measured_cp``/``measured_js``/``setpoint_cp`` at ``rate`` Hz,
``operating_state`` on change and at 1 Hz (and as the answer to a query on its key, so that a
client started later need not wait for the next one), ``scene/obstacles`` on change and at 10 Hz,
and diagnostics at 1 Hz.

A scene whose section has a simulator rig (:mod:`.rigs`) gets the rig's node extension: its own
publishers and subscribers (declared through a :class:`~.rigs.RigContext`), its messages published
with ``scene/obstacles``, and ``scene/obstacles`` carrying the obstacles where the rig says they
are now. The diagnostics count the input topics of every registered rig, whatever the scene.
"""

from __future__ import annotations

import logging
import math
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from wary.controller.formats.scene import Scene, load_scene
from wary.controller.wire import codec, keys
from wary.sim import kinematics as kin
from wary.sim.arm import ArmBehaviour
from wary.sim.diagnostics import Timings, status_document
from wary.sim.inbox import INPUT_TOPICS, Inbox
from wary.sim.layout import GeometryHook, default_obstacle_geometry, layout_scene, obstacle_id
from wary.sim.loop import MAX_CATCHUP_STEPS, run_loop
from wary.sim.publishers import Publishers
from wary.sim.rigs import RIGS, NodeExtension, RigContext, rig_input_topics
from wary.sim.teleop import TELEOP_SPEED, KeyCodes, read_keys
from wary.sim.world import TIME_STEP, World

__all__ = ["INPUT_TOPICS", "MAX_CATCHUP_STEPS", "SimConfig", "SimNode"]

log = logging.getLogger("wary.sim")
SWITCH_INTERVAL = 2e-4  # s: the GIL's switch interval while the node runs (Python's default is 5 ms)


@dataclass
class SimConfig:
    """Options of ``wary sim`` (see ``controller/commands/sim.py``)."""

    arm: str = "PSM1"
    namespace: str | None = None  # key prefix, as zenoh-bridge-ros2dds --namespace adds
    rate: float = 500.0  # Hz, measured_cp / measured_js / setpoint_cp
    enabled: bool = False
    gui: bool = False
    scene: Scene | None = None
    scene_file: Path | None = None
    plane_origin: tuple[float, float, float] | None = None
    at_start: bool = False  # start with the tool tip at the scene's start
    connect: list[str] = field(default_factory=list)
    listen: list[str] = field(default_factory=list)
    zenoh_config_file: str | None = None
    geometry_for: GeometryHook = default_obstacle_geometry
    hold_timeout: float = 0.1
    duration: float | None = None  # s, stop by itself after this long (benchmarks)

    @classmethod
    def with_scene_file(cls, path: str | Path | None, **kw) -> SimConfig:
        scene = load_scene(path) if path is not None else None
        return cls(scene=scene, scene_file=None if path is None else Path(path), **kw)


class SimNode:
    """The simulated arm and its Zenoh endpoints; call :meth:`run`, then :meth:`close`."""

    def __init__(self, config: SimConfig, session=None):
        self.cfg = config
        if not (config.rate > 0 and math.isfinite(config.rate)):
            raise ValueError(f"rate: expected a positive number of Hz, got {config.rate}")
        self.layout = layout_scene(config.scene, plane_origin=config.plane_origin, geometry_for=config.geometry_for)
        q0 = kin.HOME_JOINTS.copy()
        if config.at_start and self.layout.start is not None:
            q0 = kin.inverse_kinematics(self.layout.start, q0[3:]).q
        self.world = World(self.layout, q0=q0)  # headless; --gui shows a copy (sim/viewer.py)
        self.viewer = None
        self.arm = ArmBehaviour(q0, enabled=config.enabled, dt=TIME_STEP, hold_timeout=config.hold_timeout)
        self.frame_id = f"{config.arm}_base"
        self.extension = self._extension()
        self.inbox = Inbox(self.frame_id, self.key, INPUT_TOPICS + rig_input_topics())
        self.timings = Timings()
        self._stop = threading.Event()
        self.physics_steps = 0
        self.contacts = [0] * len(self.layout.obstacles)  # physics steps touching each obstacle
        self.overruns = 0
        self._t_start = time.monotonic()
        self._teleop_goal: np.ndarray | None = None
        self._key_codes: KeyCodes | None = None
        self._owns_session = session is None
        self._session = session
        self._pubs: Publishers | None = None
        self._subs: list = []
        try:
            if config.gui:
                from wary.sim.viewer import Viewer

                self.viewer = Viewer(self.layout, q0)
            self._open_wire()
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------------------ wire

    def key(self, topic: str, arm: bool = True) -> str:
        return keys.key(self.cfg.arm if arm else None, topic, namespace=self.cfg.namespace)

    def _extension(self) -> NodeExtension:
        """The node extension of the layout's rig, or one that does nothing."""
        rig = RIGS.get(self.layout.rig) if self.layout.rig is not None else None
        if rig is None or rig.node is None:
            return NodeExtension()
        return rig.node(RigContext(
            self.world, self.layout, self._declare_publisher, self._declare_subscriber,
            lambda topic: self.inbox.received.bump(topic), lambda topic, reason: self.inbox.drop(topic, reason),
            self.obstacle_id, lambda: self.physics_steps * TIME_STEP,
        ))

    def _declare_publisher(self, topic: str):
        pub = self._session.declare_publisher(self.key(topic))
        self._subs.append(pub)  # undeclared with the subscribers
        return pub

    def _declare_subscriber(self, topic: str, callback) -> object:
        sub = self._session.declare_subscriber(self.key(topic), callback)
        self._subs.append(sub)
        return sub

    def _open_wire(self) -> None:
        from wary.controller.wire.session import open_session

        self.key(keys.MEASURED_CP)  # a bad arm or namespace fails here, before any network
        codec.typestore()  # build the type store now, not in the first turn of the paced loop
        if self._session is None:
            self._session = open_session(self.cfg.connect, self.cfg.listen, self.cfg.zenoh_config_file)
        self._pubs = Publishers(self._session, self.key, self.frame_id)
        self._declare_subscriber(keys.SERVO_CP, self.inbox.on_servo_cp)
        self._declare_subscriber(keys.MOVE_CP, self.inbox.on_move_cp)
        self._declare_subscriber(keys.STATE_COMMAND, self.inbox.on_state_command)
        # a client that starts after the simulator asks for the state instead of waiting up to 1 s for it
        self._subs.append(self._session.declare_queryable(self.key(keys.OPERATING_STATE), self._on_state_query))
        self.extension.open()
        log.info(
            "serving %s on %s (measured_cp at %g Hz), state %s",
            self.cfg.arm,
            ", ".join(self.cfg.listen + self.cfg.connect) or "Zenoh defaults",
            self.cfg.rate,
            self.arm.state,
        )

    def _on_state_query(self, query) -> None:
        """Answer a query on ``<arm>/operating_state`` with the arm's state now (a Zenoh callback: never raises)."""
        try:
            query.reply(query.key_expr, Publishers.state_payload(self.arm.status()))
        except Exception as exc:
            log.debug("operating_state query not answered: %s", exc)

    # ------------------------------------------------------------------------------ loop

    def process_inbox(self, now: float) -> None:
        """Act on what arrived: the rig's requests, then state commands, move_cp, servo_cp."""
        q_meas, _ = self.world.joint_state()
        if self.extension.apply():
            self.publish_obstacles()
        pending = self.inbox.take()
        for cmd in pending.commands:
            before = self.arm.status()
            err = self.arm.command(cmd, q_meas, now)
            if err:
                self.inbox.ignored.bump(keys.STATE_COMMAND)
                log.warning("state_command %r refused: %s", cmd, err)
            elif self.arm.status() != before:
                log.debug("state_command %r: %s", cmd, self.arm.status())
        if pending.move is not None:
            err = self.arm.move_cp(*pending.move)
            if err:
                self.inbox.ignored.bump(keys.MOVE_CP)
                self.inbox.warn.warn("ignored move_cp", "%s", err)
        if pending.servo is not None:
            err = self.arm.servo_cp(*pending.servo)
            if err:
                self.inbox.ignored.bump(keys.SERVO_CP)
                self.inbox.warn.warn("ignored servo_cp", "%s", err)

    def physics_step(self, now: float) -> None:
        """One physics step with the arm's servo targets for ``now``; counts the obstacles touched."""
        t = time.perf_counter_ns()
        q, _ = self.world.joint_state()
        q_set, qd_set = self.arm.update(q, now)
        self.world.set_joint_targets(q_set, qd_set)
        self.world.step()
        self.physics_steps += 1
        for i in self.world.obstacle_contacts():
            self.contacts[i] += 1
        self.timings.step_ns.append(time.perf_counter_ns() - t)

    def publish_joints(self) -> None:
        t = time.perf_counter_ns()
        q, qd = self.world.joint_state()
        self._pubs.joints(q, qd, self.arm.q_set)
        self.timings.published(time.perf_counter_ns() - t)

    def arm_status(self):
        return self.arm.status()

    def publish_state(self) -> None:
        self._pubs.state(self.arm.status())

    def obstacle_id(self, i: int) -> str:
        return obstacle_id(self.layout.obstacles[i].class_name, i)

    def publish_obstacles(self) -> None:
        """``scene/obstacles`` where the obstacles are now, and the rig's own messages."""
        ids = [self.obstacle_id(i) for i in range(len(self.layout.obstacles))]
        self._pubs.obstacles(self.layout, self.world.obstacle_positions(), ids)
        self.extension.publish()

    def diagnostics(self) -> dict:
        """The JSON object published on ``<arm>/sim/status`` (:mod:`.diagnostics`)."""
        return status_document(
            self.cfg.arm, self.arm, self.inbox, self.timings, sim_time=self.physics_steps * TIME_STEP,
            wall_time=time.monotonic() - self._t_start, physics_steps=self.physics_steps, overruns=self.overruns,
            contacts={self.obstacle_id(i): n for i, n in enumerate(self.contacts)},
        )

    def publish_status(self) -> None:
        self._pubs.status(self.diagnostics())

    def teleop(self, dt: float) -> None:
        """Show the arm in the GUI window and turn its keys into commands and servo targets (``dt`` s apart)."""
        q, _ = self.world.joint_state()
        self.viewer.show(q, self.world.body_poses())
        events = self.viewer.events()
        if not events:
            self._teleop_goal = None
            return
        if self._key_codes is None:
            self._key_codes = KeyCodes.from_pybullet()
        commands, direction = read_keys(events, self._key_codes)
        if commands:
            self.inbox.put_commands(commands)
        if direction is None or not self.arm.accepts_motion:
            self._teleop_goal = None
            return
        if self._teleop_goal is None:
            self._teleop_goal = kin.tip_position(q)
        self._teleop_goal = self._teleop_goal + TELEOP_SPEED * dt * direction
        self.inbox.put_servo(self._teleop_goal.copy())

    def stop(self) -> None:
        """Ask :meth:`run` to return (safe from signal handlers and other threads)."""
        self._stop.set()

    def run(self) -> None:
        """Serve until :meth:`stop` (or ``duration`` s); returns after the loop ends."""
        self._t_start = time.monotonic()
        previous_interval = sys.getswitchinterval()
        # PyBullet keeps the GIL through a physics step, and Python's default 5 ms switch interval
        # would then hold each servo_cp in the receiving callback for up to 5 ms more
        sys.setswitchinterval(SWITCH_INTERVAL)
        try:
            run_loop(self, dt=TIME_STEP, rate=self.cfg.rate, stop=self._stop, t0=self._t_start,
                     duration=self.cfg.duration)
        finally:
            sys.setswitchinterval(previous_interval)

    def close(self) -> None:
        """Undeclare everything, close the session (if this node opened it) and PyBullet."""
        for sub in self._subs:
            try:
                sub.undeclare()
            except Exception:
                pass
        self._subs = []
        if self._pubs is not None:
            self._pubs.close()
            self._pubs = None
        if self._owns_session and self._session is not None:
            try:
                self._session.close()
            except Exception:
                pass
            self._session = None
        if getattr(self, "viewer", None) is not None:
            self.viewer.close()
            self.viewer = None
        if getattr(self, "world", None) is not None:
            self.world.close()
        inbox = getattr(self, "inbox", None)
        if inbox is not None:
            log.info("stopped after %d physics steps; dropped %s, ignored %s", self.physics_steps,
                     inbox.dropped.snapshot(), inbox.ignored.snapshot())
