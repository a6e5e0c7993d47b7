"""The simulator's inbox: what its Zenoh callbacks decoded, waiting for the loop, and the drop counters.

Zenoh callbacks only decode and queue: the latest ``servo_cp`` and ``move_cp`` win, every
``state_command`` is kept in order. A payload that does not decode, has a zero stamp or names a
frame other than ``<arm>_base`` (or none) is dropped and counted, never raised; each drop is also
logged (rate-limited) at WARNING. ``received`` counts every message that arrived, ``dropped`` the
malformed ones, ``ignored`` the well-formed ones the arm refused (the loop counts those: not
enabled, not homed, unknown command).
"""

from __future__ import annotations

import collections
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from wary.controller.wire import codec, keys
from wary.controller.wire.counters import Counters
from wary.controller.wire.errors import DecodeError

log = logging.getLogger("wary.sim")

#: The arm's input topics (the registered rigs add theirs, :func:`wary.sim.rigs.rig_input_topics`).
INPUT_TOPICS = (keys.SERVO_CP, keys.MOVE_CP, keys.STATE_COMMAND)


class RateLimitedLog:
    """WARNING messages, at most one per ``period`` s for each topic (a flood of bad messages logs a few)."""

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


@dataclass(frozen=True)
class Pending:
    """What the loop takes from the inbox: state commands in order, the latest servo_cp and move_cp.

    ``servo`` and ``move`` are (position (3,) m in ``<arm>_base``, arrival on the monotonic clock s), or None.
    """

    commands: list[str]
    servo: tuple[np.ndarray, float] | None
    move: tuple[np.ndarray, float] | None


class Inbox:
    """Decoded commands and their counters.

    Parameters
    ----------
    frame_id: the only frame a pose may name besides none (``<arm>_base``).
    key: topic -> its Zenoh key, for the log messages.
    topics: the counted input topics.
    """

    def __init__(self, frame_id: str, key: Callable[[str], str], topics: tuple[str, ...] = INPUT_TOPICS):
        self.frame_id = frame_id
        self._key = key
        self.received = Counters(topics)
        self.dropped = Counters(topics)
        self.ignored = Counters(topics)
        self.warn = RateLimitedLog()
        self._lock = threading.Lock()
        self._servo: tuple[np.ndarray, float] | None = None
        self._move: tuple[np.ndarray, float] | None = None
        self._commands: collections.deque[str] = collections.deque()

    def drop(self, topic: str, reason: str) -> None:
        """Count a malformed message on ``topic`` and log why (rate-limited)."""
        n = self.dropped.bump(topic)
        self.warn.warn(topic, "dropped malformed %s on %s (%d so far): %s", topic, self._key(topic), n, reason)

    def _decode_pose(self, sample, topic: str) -> np.ndarray | None:
        self.received.bump(topic)
        try:
            msg = codec.decode_pose_stamped(sample.payload.to_bytes())
        except DecodeError as exc:
            self.drop(topic, str(exc))
            return None
        except Exception as exc:  # never let a callback die
            self.drop(topic, f"{type(exc).__name__}: {exc}")
            return None
        if msg.stamp == 0.0:
            self.drop(topic, "zero stamp (invalid data)")
            return None
        if msg.frame_id not in ("", self.frame_id):
            self.drop(topic, f"frame_id {msg.frame_id!r}, expected {self.frame_id!r}")
            return None
        return np.array(msg.position)

    def on_servo_cp(self, sample) -> None:
        pos = self._decode_pose(sample, keys.SERVO_CP)
        if pos is not None:
            self.put_servo(pos)

    def on_move_cp(self, sample) -> None:
        pos = self._decode_pose(sample, keys.MOVE_CP)
        if pos is not None:
            with self._lock:
                self._move = (pos, time.monotonic())

    def on_state_command(self, sample) -> None:
        topic = keys.STATE_COMMAND
        self.received.bump(topic)
        try:
            msg = codec.decode_string_stamped(sample.payload.to_bytes())
        except Exception as exc:
            self.drop(topic, str(exc))
            return
        self.put_commands([msg.string])

    def put_servo(self, position: np.ndarray) -> None:
        """Queue a servo target (3,) m, arriving now (a callback, or the GUI's keys)."""
        with self._lock:
            self._servo = (position, time.monotonic())

    def put_commands(self, commands: list[str]) -> None:
        """Queue state commands in order (a callback, or the GUI's keys)."""
        with self._lock:
            self._commands.extend(commands)

    def take(self) -> Pending:
        """Everything queued since the last call, emptying the inbox."""
        with self._lock:
            pending = Pending(list(self._commands), self._servo, self._move)
            self._commands.clear()
            self._servo = self._move = None
        return pending
