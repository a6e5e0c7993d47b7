"""A plain Zenoh client of the controller and the arm: what ``wary demo``, the tests and the bench use.

It subscribes to ``<arm>/measured_cp``, ``<arm>/operating_state``, ``<arm>/servo_cp``,
``controller/status`` and ``<arm>/sim/status`` (the simulator's diagnostics, absent on a real arm),
and publishes ``state_command``, ``move_cp``, ``controller/goal`` and obstacle lists. Callbacks
only store what arrives (with the receiver's monotonic arrival time).
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable, Sequence

import numpy as np
from wary.controller.wire import codec, keys
from wary.controller.wire.errors import DecodeError


def wait_until(predicate: Callable[[], bool], timeout: float, period: float = 0.01) -> bool:
    """Poll ``predicate()`` every ``period`` s until it is true or ``timeout`` s pass."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(period)
    return bool(predicate())


def motion_ended(status: dict) -> bool:
    """The controller is done with its goal: holding, a fault, or stopped for good (a protective
    stop is a pause: the motion resumes by itself once the path is clear)."""
    st = status["state"]
    return st in ("holding", "fault") or (st == "stopped" and not status["reason"].startswith("protective stop"))


class ControllerClient:
    """A peer connected to ``endpoints`` only (multicast scouting off).

    Parameters
    ----------
    endpoints: Zenoh endpoints, e.g. the simulator's and the controller's listeners.
    arm: the arm's name. obstacles_key: where :meth:`publish_obstacles` publishes.
    config_file: a Zenoh JSON5 configuration (e.g. ``deploy/zenoh/operator.json5``): its mode and
        security settings are kept; without one the client is a peer.
    namespace: the key prefix of a bridge or controller started with ``--namespace``.
    """

    def __init__(self, endpoints: Sequence[str], arm: str = keys.DEFAULT_ARM, obstacles_key: str = keys.SCENE_OBSTACLES,
                 config_file=None, namespace: str | None = None):
        import zenoh
        from wary.controller.wire.session import open_session

        self.arm = arm
        self.frame_id = f"{arm}_base"
        self.session = open_session(list(endpoints), (), config_file, mode=None if config_file else "peer")
        self._lock = threading.Lock()
        self.poses: list[tuple[float, np.ndarray]] = []  # (arrival, position), while recording
        self.recording = False
        self.pose: np.ndarray | None = None
        self.pose_arrival = 0.0
        self.n_poses = 0
        self.state: codec.OperatingState | None = None
        self.status: dict | None = None
        self.statuses: list[dict] = []  # every controller/status, while recording
        self.sim_status: dict | None = None
        self.servo_arrivals: list[float] = []  # arrival times of servo_cp, while recording
        self.last_servo: float | None = None
        self.n_servo = 0
        def k(a, topic):
            return keys.key(a, topic, namespace=namespace)

        self._subs = [
            self.session.declare_subscriber(k(arm, keys.MEASURED_CP), self._on_pose),
            self.session.declare_subscriber(k(arm, keys.OPERATING_STATE), self._on_state),
            self.session.declare_subscriber(k(arm, keys.SERVO_CP), self._on_servo),
            self.session.declare_subscriber(k(None, keys.CONTROLLER_STATUS), self._on_status),
            self.session.declare_subscriber(k(arm, keys.SIM_STATUS), self._on_sim_status),
        ]
        block = {"congestion_control": zenoh.CongestionControl.BLOCK}
        self._pubs = {
            keys.STATE_COMMAND: self.session.declare_publisher(k(arm, keys.STATE_COMMAND), **block),
            keys.MOVE_CP: self.session.declare_publisher(k(arm, keys.MOVE_CP), **block),
            keys.CONTROLLER_GOAL: self.session.declare_publisher(k(None, keys.CONTROLLER_GOAL), **block),
            "obstacles": self.session.declare_publisher(k(None, obstacles_key), **block),
        }

    # ------------------------------------------------------------------ callbacks

    def _on_pose(self, sample) -> None:
        t = time.monotonic()
        try:
            msg = codec.decode_pose_stamped(sample.payload.to_bytes())
        except DecodeError:
            return
        with self._lock:
            self.pose, self.pose_arrival = np.array(msg.position), t
            self.n_poses += 1
            if self.recording:
                self.poses.append((t, self.pose))

    def _on_state(self, sample) -> None:
        try:
            self.state = codec.decode_operating_state(sample.payload.to_bytes())
        except DecodeError:
            pass

    def _on_servo(self, sample) -> None:
        t = time.monotonic()
        with self._lock:
            self.last_servo = t
            self.n_servo += 1
            if self.recording:
                self.servo_arrivals.append(t)

    def _on_status(self, sample) -> None:
        try:
            doc = json.loads(codec.decode_string(sample.payload.to_bytes()))
        except (DecodeError, ValueError):
            return
        with self._lock:
            self.status = doc
            if self.recording:
                self.statuses.append(doc)

    def _on_sim_status(self, sample) -> None:
        try:
            self.sim_status = json.loads(codec.decode_string(sample.payload.to_bytes()))
        except (DecodeError, ValueError):
            pass

    # ------------------------------------------------------------------ recording

    def start_recording(self) -> None:
        with self._lock:
            self.poses, self.statuses, self.servo_arrivals = [], [], []
            self.recording = True

    def stop_recording(self) -> np.ndarray:
        """Stop; returns the recorded positions (n, 3), m."""
        with self._lock:
            self.recording = False
            return np.array([p for _, p in self.poses]).reshape(-1, 3)

    # ------------------------------------------------------------------ reading

    def position(self) -> np.ndarray:
        with self._lock:
            if self.pose is None:
                raise RuntimeError(f"no {self.arm}/measured_cp received")
            return self.pose.copy()

    def fresh_status(self, timeout: float = 3.0) -> dict | None:
        """The next ``controller/status`` published after now (None on timeout)."""
        with self._lock:
            self.status = None
        wait_until(lambda: self.status is not None, timeout)
        return self.status

    def fresh_sim_status(self, timeout: float = 3.0) -> dict | None:
        """The next ``<arm>/sim/status`` published after now (None on timeout)."""
        self.sim_status = None
        wait_until(lambda: self.sim_status is not None, timeout)
        return self.sim_status

    def wait_state(self, states: Sequence[str], timeout: float) -> dict | None:
        """Wait for a controller status whose state is one of ``states``; returns it (None on timeout)."""
        ok = wait_until(lambda: self.status is not None and self.status["state"] in states, timeout, 0.005)
        return self.status if ok else None

    # ------------------------------------------------------------------ commands

    def _pose(self, position) -> bytes:
        return codec.encode_pose_stamped(
            codec.PoseStamped(np.asarray(position, float), stamp=time.time(), frame_id=self.frame_id))

    def command(self, text: str) -> None:
        self._pubs[keys.STATE_COMMAND].put(codec.encode_string_stamped(codec.StringStamped(text, time.time())))

    def move(self, position) -> None:
        self._pubs[keys.MOVE_CP].put(self._pose(position))

    def send_goal(self, position) -> None:
        self._pubs[keys.CONTROLLER_GOAL].put(self._pose(position))

    def publish_obstacles(self, detections: Sequence[codec.Detection]) -> None:
        self._pubs["obstacles"].put(codec.encode_detections(
            codec.DetectionArray(tuple(detections), time.time(), self.frame_id)))

    def put_raw(self, key: str, payload: bytes) -> None:
        """Publish raw bytes on any key (for robustness tests)."""
        self.session.put(key, payload)

    def enable_and_home(self, timeout: float = 20.0) -> bool:
        """Enable and home the arm; True once it reports ENABLED, homed and not busy (a fresh report)."""
        self.state = None
        self.command("enable")
        self.command("home")
        time.sleep(0.05)

        def ready() -> bool:
            s = self.state
            return s is not None and s.state == "ENABLED" and s.is_homed and not s.is_busy

        return wait_until(ready, timeout)

    def move_to(self, position, tolerance: float = 5e-4, timeout: float = 20.0) -> bool:
        """``move_cp`` to ``position`` (3,) m and wait until the arm is there and no longer busy."""
        target = np.asarray(position, float)
        self.move(target)
        time.sleep(0.05)

        def there() -> bool:
            s = self.state
            return (self.pose is not None and float(np.linalg.norm(self.position() - target)) <= tolerance
                    and s is not None and not s.is_busy)

        return wait_until(there, timeout)

    def close(self) -> None:
        for s in self._subs:
            try:
                s.undeclare()
            except Exception:
                pass
        for p in self._pubs.values():
            try:
                p.undeclare()
            except Exception:
                pass
        self.session.close()
