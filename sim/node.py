"""``wary sim``'s process: the PyBullet PSM served over Zenoh with the dVRK's keys and messages.

One loop on the main thread, paced with sleeps on the monotonic clock (never a busy wait, which
would starve Zenoh's threads): physics at 1 kHz (catching up in small batches when a sleep
overshoots), ``measured_cp``/``measured_js``/``setpoint_cp`` at ``rate`` Hz, ``operating_state``
on change and at 1 Hz, ``scene/obstacles`` on change and at 10 Hz, and diagnostics on
``<arm>/sim/status`` at 1 Hz.

Zenoh callbacks only decode and queue: the latest ``servo_cp`` and ``move_cp`` win, every
``state_command`` is kept in order. A payload that does not decode, has a zero stamp or names a
frame other than ``<arm>_base`` (or none) is dropped and counted, never raised.

Diagnostics (``<arm>/sim/status``, std_msgs/String holding one JSON object)::

    {"arm": "PSM1", "state": "ENABLED", "is_homed": true, "is_busy": false, "mode": "servo",
     "fault": "", "received": {"servo_cp": 812, ...}, "dropped": {"servo_cp": 0, ...},
     "ignored": {"servo_cp": 0, ...}, "clamped": 0, "sim_time": 12.3, "wall_time": 12.3,
     "physics_steps": 12345,
     "overruns": 0, "step_us_p50": 21.0, "step_us_p99": 48.2, "publish_us_p50": 80.1,
     "publish_us_p99": 150.3, "publish_hz": 499.8, "contacts": {"cat_0": 0, ...}}

``dropped`` counts malformed messages per topic, ``ignored`` well-formed ones the arm refused
(not enabled, not homed, unknown command).

A sweeping-task scene (loose objects, :mod:`.sweep`) publishes its objects' current positions on
``scene/obstacles``, their report on ``<arm>/sim/objects`` (with ``scene/obstacles``, and right
after a placement) and obeys ``<arm>/sim/place_objects``. ``contacts`` counts, per obstacle (keyed by its
detection id on ``scene/obstacles``), the physics steps in which the arm touched it.
Each drop is also logged (rate-limited) at WARNING.
"""

from __future__ import annotations

import collections
import json
import logging
import math
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from wary.controller.formats.scene import Scene, load_scene
from wary.controller.wire import codec, keys
from wary.controller.wire.counters import Counters
from wary.controller.wire.errors import DecodeError
from wary.sim import kinematics as kin
from wary.sim.arm import ArmBehaviour
from wary.sim.layout import GeometryHook, default_obstacle_geometry, layout_scene
from wary.sim.teleop import TELEOP_SPEED, KeyCodes, read_keys
from wary.sim.world import TIME_STEP, World

log = logging.getLogger("wary.sim")

INPUT_TOPICS = (keys.SERVO_CP, keys.MOVE_CP, keys.STATE_COMMAND, keys.SIM_PLACE_OBJECTS)
MAX_CATCHUP_STEPS = 50  # physics steps run back to back before the loop gives up and resyncs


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


class _RateLimitedLog:
    def __init__(self, period: float = 1.0):
        self.period = period
        self._last: dict[str, float] = {}
        self._lock = threading.Lock()

    def warn(self, topic: str, msg: str, *args) -> None:
        now = time.monotonic()
        with self._lock:
            if now - self._last.get(topic, -math.inf) < self.period:
                return
            self._last[topic] = now
        log.warning(msg, *args)


class SimNode:
    """The simulated arm and its Zenoh endpoints; call :meth:`run`, then :meth:`close`."""

    def __init__(self, config: SimConfig, session=None):
        self.cfg = config
        if not (config.rate > 0 and math.isfinite(config.rate)):
            raise ValueError(f"rate: expected a positive number of Hz, got {config.rate}")
        self.layout = layout_scene(
            config.scene, plane_origin=config.plane_origin, geometry_for=config.geometry_for
        )
        q0 = kin.HOME_JOINTS.copy()
        if config.at_start and self.layout.start is not None:
            q0 = kin.inverse_kinematics(self.layout.start, q0[3:]).q
        self.world = World(self.layout, q0=q0)  # headless; --gui shows a copy (sim/viewer.py)
        self.viewer = None
        self.arm = ArmBehaviour(
            q0, enabled=config.enabled, dt=TIME_STEP, hold_timeout=config.hold_timeout
        )
        self.frame_id = f"{config.arm}_base"
        self.received = Counters(INPUT_TOPICS)
        self.dropped = Counters(INPUT_TOPICS)
        self.ignored = Counters(INPUT_TOPICS)
        self._warn = _RateLimitedLog()
        self._servo: tuple[np.ndarray, float] | None = None
        self._move: tuple[np.ndarray, float] | None = None
        self._commands: collections.deque[str] = collections.deque()
        self._placements: collections.deque[tuple[int, list]] = collections.deque()
        self._inbox_lock = threading.Lock()
        self._stop = threading.Event()
        self._step_ns: collections.deque[int] = collections.deque(maxlen=20000)
        self._pub_times: collections.deque[float] = collections.deque(maxlen=4000)
        self._pub_ns: collections.deque[int] = collections.deque(maxlen=10000)
        self.physics_steps = 0
        self.contacts = [0] * len(self.layout.obstacles)  # physics steps touching each obstacle
        self.overruns = 0
        self._t_start = time.monotonic()
        self._teleop_goal: np.ndarray | None = None
        self._key_codes: KeyCodes | None = None
        self._owns_session = session is None
        self._session = session
        self._pubs: dict[str, object] = {}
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

    def _open_wire(self) -> None:
        import zenoh
        from wary.controller.wire.session import open_session

        self.key(keys.MEASURED_CP)  # a bad arm or namespace fails here, before any network
        codec.typestore()  # build the type store now, not in the first turn of the paced loop
        if self._session is None:
            self._session = open_session(
                self.cfg.connect, self.cfg.listen, self.cfg.zenoh_config_file
            )
        fast = {
            "priority": zenoh.Priority.REAL_TIME,
            "express": True,
            "congestion_control": zenoh.CongestionControl.DROP,
        }
        for topic in (keys.MEASURED_CP, keys.MEASURED_JS, keys.SETPOINT_CP):
            self._pubs[topic] = self._session.declare_publisher(self.key(topic), **fast)
        self._pubs[keys.OPERATING_STATE] = self._session.declare_publisher(
            self.key(keys.OPERATING_STATE)
        )
        self._pubs[keys.SIM_STATUS] = self._session.declare_publisher(self.key(keys.SIM_STATUS))
        self._pubs[keys.SCENE_OBSTACLES] = self._session.declare_publisher(
            self.key(keys.SCENE_OBSTACLES, arm=False)
        )
        self._subs = [
            self._session.declare_subscriber(self.key(keys.SERVO_CP), self._on_servo_cp),
            self._session.declare_subscriber(self.key(keys.MOVE_CP), self._on_move_cp),
            self._session.declare_subscriber(self.key(keys.STATE_COMMAND), self._on_state_command),
        ]
        if self._loose():
            self._pubs[keys.SIM_OBJECTS] = self._session.declare_publisher(self.key(keys.SIM_OBJECTS))
            self._subs.append(self._session.declare_subscriber(self.key(keys.SIM_PLACE_OBJECTS),
                                                               self._on_place_objects))
        log.info(
            "serving %s on %s (measured_cp at %g Hz), state %s",
            self.cfg.arm,
            ", ".join(self.cfg.listen + self.cfg.connect) or "Zenoh defaults",
            self.cfg.rate,
            self.arm.state,
        )

    def _drop(self, topic: str, reason: str) -> None:
        n = self.dropped.bump(topic)
        self._warn.warn(
            topic, "dropped malformed %s on %s (%d so far): %s", topic, self.key(topic), n, reason
        )

    def _decode_pose(self, sample, topic: str) -> np.ndarray | None:
        self.received.bump(topic)
        try:
            msg = codec.decode_pose_stamped(sample.payload.to_bytes())
        except DecodeError as exc:
            self._drop(topic, str(exc))
            return None
        except Exception as exc:  # never let a callback die
            self._drop(topic, f"{type(exc).__name__}: {exc}")
            return None
        if msg.stamp == 0.0:
            self._drop(topic, "zero stamp (invalid data)")
            return None
        if msg.frame_id not in ("", self.frame_id):
            self._drop(topic, f"frame_id {msg.frame_id!r}, expected {self.frame_id!r}")
            return None
        return np.array(msg.position)

    def _on_servo_cp(self, sample) -> None:
        pos = self._decode_pose(sample, keys.SERVO_CP)
        if pos is not None:
            with self._inbox_lock:
                self._servo = (pos, time.monotonic())

    def _on_move_cp(self, sample) -> None:
        pos = self._decode_pose(sample, keys.MOVE_CP)
        if pos is not None:
            with self._inbox_lock:
                self._move = (pos, time.monotonic())

    def _on_state_command(self, sample) -> None:
        topic = keys.STATE_COMMAND
        self.received.bump(topic)
        try:
            msg = codec.decode_string_stamped(sample.payload.to_bytes())
        except Exception as exc:
            self._drop(topic, str(exc))
            return
        with self._inbox_lock:
            self._commands.append(msg.string)

    def _loose(self) -> list[int]:
        rig = self.world.rig
        return rig.loose if rig is not None else []

    def _on_place_objects(self, sample) -> None:
        from wary.sim.sweep import PlacementError, parse_placement

        topic = keys.SIM_PLACE_OBJECTS
        self.received.bump(topic)
        try:
            text = codec.decode_string(sample.payload.to_bytes())
            ids = {self._obstacle_id(i): i for i in range(len(self.layout.obstacles))}
            request = parse_placement(text, ids, set(self._loose()))
        except (DecodeError, PlacementError) as exc:
            self._drop(topic, str(exc))
            return
        with self._inbox_lock:
            self._placements.append(request)

    # ------------------------------------------------------------------------------ loop

    def _process_inbox(self, q_meas: np.ndarray, now: float) -> None:
        with self._inbox_lock:
            commands = list(self._commands)
            self._commands.clear()
            servo, self._servo = self._servo, None
            move, self._move = self._move, None
            placements = list(self._placements)
            self._placements.clear()
        for seq, items in placements:
            self.world.rig.place(seq, items)
            log.info("placed %d object(s) (request %d)", len(items), seq)
        if placements:
            self._publish_obstacles()
        for cmd in commands:
            before = self.arm.status()
            err = self.arm.command(cmd, q_meas, now)
            if err:
                self.ignored.bump(keys.STATE_COMMAND)
                log.warning("state_command %r refused: %s", cmd, err)
            elif self.arm.status() != before:
                log.debug("state_command %r: %s", cmd, self.arm.status())
        if move is not None:
            err = self.arm.move_cp(move[0], move[1])
            if err:
                self.ignored.bump(keys.MOVE_CP)
                self._warn.warn("ignored move_cp", "%s", err)
        if servo is not None:
            err = self.arm.servo_cp(servo[0], servo[1])
            if err:
                self.ignored.bump(keys.SERVO_CP)
                self._warn.warn("ignored servo_cp", "%s", err)

    def _physics_step(self, now: float) -> None:
        t = time.perf_counter_ns()
        q, _ = self.world.joint_state()
        q_set, qd_set = self.arm.update(q, now)
        self.world.set_joint_targets(q_set, qd_set)
        self.world.step()
        self.physics_steps += 1
        for i in self.world.obstacle_contacts():
            self.contacts[i] += 1
        self._step_ns.append(time.perf_counter_ns() - t)

    def _pose_msg(self, q: np.ndarray, stamp: float) -> bytes:
        t = kin.forward_kinematics(q)
        return codec.encode_pose_stamped(
            codec.PoseStamped(t[:3, 3], kin.rotation_to_quaternion(t[:3, :3]), stamp, self.frame_id)
        )

    def _publish_fast(self) -> None:
        t = time.perf_counter_ns()
        q, qd = self.world.joint_state()
        stamp = time.time()
        self._pubs[keys.MEASURED_CP].put(self._pose_msg(q, stamp))
        self._pubs[keys.MEASURED_JS].put(
            codec.encode_joint_state(codec.JointState(kin.JOINT_NAMES, q, qd, (), stamp, ""))
        )
        self._pubs[keys.SETPOINT_CP].put(self._pose_msg(self.arm.q_set, stamp))
        self._pub_times.append(time.monotonic())
        self._pub_ns.append(time.perf_counter_ns() - t)

    def _publish_state(self) -> None:
        s = self.arm.status()
        self._pubs[keys.OPERATING_STATE].put(
            codec.encode_operating_state(
                codec.OperatingState(s.state, s.is_homed, s.is_busy, time.time(), "")
            )
        )

    def _obstacle_id(self, i: int) -> str:
        return f"{self.layout.obstacles[i].class_name}_{i}"

    def _publish_obstacles(self) -> None:
        positions = self.world.obstacle_positions()
        dets = tuple(
            codec.Detection(ob.class_name, positions[i], ob.size, id=self._obstacle_id(i))
            for i, ob in enumerate(self.layout.obstacles)
        )
        self._pubs[keys.SCENE_OBSTACLES].put(
            codec.encode_detections(codec.DetectionArray(dets, time.time(), self.frame_id))
        )
        if keys.SIM_OBJECTS in self._pubs:
            report = self.world.rig.report(self.physics_steps * TIME_STEP)
            self._pubs[keys.SIM_OBJECTS].put(codec.encode_string(json.dumps(report)))

    def diagnostics(self) -> dict:
        """The JSON object published on ``<arm>/sim/status``."""
        steps = np.array(self._step_ns, dtype=float) / 1000.0
        pubs = np.array(self._pub_ns, dtype=float) / 1000.0
        now = time.monotonic()
        recent = [t for t in self._pub_times if now - t <= 1.0]
        hz = (
            (len(recent) - 1) / (recent[-1] - recent[0])
            if len(recent) > 2 and recent[-1] > recent[0]
            else 0.0
        )
        s = self.arm.status()
        return {
            "arm": self.cfg.arm,
            "state": s.state,
            "is_homed": s.is_homed,
            "is_busy": s.is_busy,
            "mode": self.arm.mode,
            "fault": self.arm.fault_reason,
            "received": self.received.snapshot(),
            "dropped": self.dropped.snapshot(),
            "ignored": self.ignored.snapshot(),
            "clamped": self.arm.clamped,
            "sim_time": self.physics_steps * TIME_STEP,
            "wall_time": time.monotonic() - self._t_start,
            "physics_steps": self.physics_steps,
            "overruns": self.overruns,
            "step_us_p50": float(np.percentile(steps, 50)) if len(steps) else 0.0,
            "step_us_p99": float(np.percentile(steps, 99)) if len(steps) else 0.0,
            "publish_us_p50": float(np.percentile(pubs, 50)) if len(pubs) else 0.0,
            "publish_us_p99": float(np.percentile(pubs, 99)) if len(pubs) else 0.0,
            "publish_hz": round(hz, 2),
            "contacts": {self._obstacle_id(i): n for i, n in enumerate(self.contacts)},
        }

    def _publish_status(self) -> None:
        self._pubs[keys.SIM_STATUS].put(codec.encode_string(json.dumps(self.diagnostics())))

    def _teleop(self, dt: float) -> None:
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
            with self._inbox_lock:
                self._commands.extend(commands)
        if direction is None or not self.arm.accepts_motion:
            self._teleop_goal = None
            return
        if self._teleop_goal is None:
            self._teleop_goal = kin.tip_position(q)
        self._teleop_goal = self._teleop_goal + TELEOP_SPEED * dt * direction
        with self._inbox_lock:
            self._servo = (self._teleop_goal.copy(), time.monotonic())

    def stop(self) -> None:
        """Ask :meth:`run` to return (safe from signal handlers and other threads)."""
        self._stop.set()

    def run(self) -> None:
        """Serve until :meth:`stop` (or ``duration`` s); returns after the loop ends."""
        dt = TIME_STEP
        pub_period = 1.0 / self.cfg.rate
        t0 = self._t_start = time.monotonic()
        next_pub = t0
        next_state = t0
        next_obstacles = t0
        next_status = t0 + 0.2
        next_teleop = t0
        last_state = None
        end = None if self.cfg.duration is None else t0 + self.cfg.duration
        while not self._stop.is_set():
            now = time.monotonic()
            if end is not None and now >= end:
                break
            due = int((now - t0) / dt) + 1 - self.physics_steps
            if due > MAX_CATCHUP_STEPS:
                self.overruns += 1
                log.debug(
                    "overrun at step %d: %d steps late, resynchronising", self.physics_steps, due
                )
                t0 = now - self.physics_steps * dt
                due = 1
            if due > 0:
                q, _ = self.world.joint_state()
                self._process_inbox(q, now)
                for _ in range(due):
                    self._physics_step(now)
            if now >= next_pub:
                self._publish_fast()
                next_pub += pub_period  # a little late: catch up on the next turns
                if now - next_pub > 5 * pub_period:  # far behind: resynchronise
                    next_pub = now + pub_period
            status = self.arm.status()
            if status != last_state or now >= next_state:
                self._publish_state()
                if status != last_state and last_state is not None:
                    log.info("operating state %s", status)
                last_state = status
                next_state = now + 1.0
            if now >= next_obstacles:
                self._publish_obstacles()
                next_obstacles = now + 0.1
            if now >= next_status:
                self._publish_status()
                next_status = now + 1.0
            if self.viewer is not None and now >= next_teleop:
                self._teleop(0.02)
                next_teleop = now + 0.02
            wake = min(t0 + self.physics_steps * dt, next_pub)
            delay = wake - time.monotonic()
            if delay > 0:
                time.sleep(delay)

    def close(self) -> None:
        """Undeclare everything, close the session (if this node opened it) and PyBullet."""
        for sub in self._subs:
            try:
                sub.undeclare()
            except Exception:
                pass
        self._subs = []
        for pub in self._pubs.values():
            try:
                pub.undeclare()
            except Exception:
                pass
        self._pubs = {}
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
        log.info(
            "stopped after %d physics steps; dropped %s, ignored %s",
            self.physics_steps,
            self.dropped.snapshot(),
            self.ignored.snapshot(),
        )
