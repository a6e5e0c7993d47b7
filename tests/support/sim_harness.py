"""Test helpers: a plain Zenoh client of the arm's wire contract (the simulator runs elsewhere)."""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import zenoh
from wary.controller.wire import codec, keys
from wary.controller.wire.session import zenoh_config
from wary.sim.launch import wait_until

__all__ = ["ArmClient", "wait_until"]


class ArmClient:
    """Subscribes to measured_cp, operating_state and sim/status of ``arm``; publishes commands.

    Peer mode, connected to ``endpoint`` only (multicast scouting off), so tests do not cross-talk.
    """

    def __init__(self, endpoint: str, arm: str = "PSM1"):
        self.arm = arm
        self.session = zenoh.open(zenoh_config(connect=[endpoint], mode="peer"))
        self._lock = threading.Lock()
        self.poses: list[tuple[float, codec.PoseStamped]] = []  # (arrival monotonic, msg)
        self.state: codec.OperatingState | None = None
        self.status: dict | None = None
        self.obstacles: codec.DetectionArray | None = None
        self._subs = [
            self.session.declare_subscriber(keys.key(arm, keys.MEASURED_CP), self._on_cp),
            self.session.declare_subscriber(keys.key(arm, keys.OPERATING_STATE), self._on_state),
            self.session.declare_subscriber(keys.key(arm, keys.SIM_STATUS), self._on_status),
            self.session.declare_subscriber(
                keys.key(None, keys.SCENE_OBSTACLES), self._on_obstacles
            ),
        ]
        block = {"congestion_control": zenoh.CongestionControl.BLOCK}
        self.pub = {
            t: self.session.declare_publisher(keys.key(arm, t), **block)
            for t in (keys.SERVO_CP, keys.MOVE_CP, keys.STATE_COMMAND)
        }

    def _on_cp(self, sample) -> None:
        msg = codec.decode_pose_stamped(sample.payload.to_bytes())
        with self._lock:
            self.poses.append((time.monotonic(), msg))

    def _on_state(self, sample) -> None:
        self.state = codec.decode_operating_state(sample.payload.to_bytes())

    def _on_status(self, sample) -> None:
        self.status = json.loads(codec.decode_string(sample.payload.to_bytes()))

    def _on_obstacles(self, sample) -> None:
        self.obstacles = codec.decode_detections(sample.payload.to_bytes())

    # ------------------------------------------------------------------ reading

    def n_poses(self) -> int:
        with self._lock:
            return len(self.poses)

    def poses_since(self, n: int) -> list[codec.PoseStamped]:
        with self._lock:
            return [m for _, m in self.poses[n:]]

    def position(self) -> np.ndarray:
        with self._lock:
            return np.array(self.poses[-1][1].position)

    def wait_poses(self, n: int = 1, timeout: float = 20.0) -> bool:
        start = self.n_poses()
        return wait_until(lambda: self.n_poses() >= start + n, timeout)

    def fresh_status(self, timeout: float = 3.0) -> dict:
        """The next sim/status published after now."""
        self.status = None
        assert wait_until(lambda: self.status is not None, timeout), "no sim/status"
        return self.status

    # ------------------------------------------------------------------ commands

    def command(self, text: str) -> None:
        self.pub[keys.STATE_COMMAND].put(
            codec.encode_string_stamped(codec.StringStamped(text, time.time()))
        )

    def servo(self, position) -> None:
        msg = codec.PoseStamped(
            np.asarray(position, dtype=float), stamp=time.time(), frame_id=f"{self.arm}_base"
        )
        self.pub[keys.SERVO_CP].put(codec.encode_pose_stamped(msg))

    def move(self, position) -> None:
        msg = codec.PoseStamped(
            np.asarray(position, dtype=float), stamp=time.time(), frame_id=f"{self.arm}_base"
        )
        self.pub[keys.MOVE_CP].put(codec.encode_pose_stamped(msg))

    def enable_and_home(self, timeout: float = 10.0) -> None:
        self.command("enable")
        self.command("home")

        def ready():
            s = self.state
            return s is not None and s.state == "ENABLED" and s.is_homed and not s.is_busy

        # wait for the move to start (busy) or be already done, then for it to end
        time.sleep(0.05)
        assert wait_until(ready, timeout), f"not homed: {self.state}"

    def close(self) -> None:
        for s in self._subs:
            s.undeclare()
        for p in self.pub.values():
            p.undeclare()
        self.session.close()
