"""The simulator's inbox: what its Zenoh callbacks decoded, waiting for the loop, and the drop counters.

Zenoh callbacks only decode and queue: the latest ``servo_cp`` and ``move_cp`` win, every
``state_command`` is kept in order. A payload that does not decode, has a zero stamp or names a
frame other than ``<arm>_base`` (or none) is dropped and counted, never raised; each drop is also
logged (rate-limited) at WARNING. ``received`` counts every message that arrived, ``dropped`` the
malformed ones, ``ignored`` the well-formed ones the arm refused (the loop counts those: not
enabled, not homed, unknown command). :class:`DeliveryDelays` measures how late each ``servo_cp``
came (``servo_cp_late`` in ``sim/status``).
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


LATE_COMMAND = 0.010  # s: a servo_cp delivered this much later than the stream's best came late
DELAY_WINDOW = 2.0  # s over which the stream's best delivery is taken


class DeliveryDelays:
    """How late each ``servo_cp`` reached the simulator, over the best of its stream.

    ``lag = arrival - stamp`` (both wall clocks; their offset, the network's and the fastest
    delivery cancel in the excess over the smallest lag of the last ``DELAY_WINDOW`` s). A command
    that came more than ``LATE_COMMAND`` late is counted: the arm then shows the controller's
    command late, and the controller, which cannot tell, sees a tracking error of ``speed * delay``.

    :meth:`arrived` runs on Zenoh's callback thread and :meth:`max_ms` on the loop's: both hold a lock
    (iterating the deque while the other appended raised "deque mutated during iteration" and ended
    the simulator).
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.late = 0  # commands delivered more than LATE_COMMAND after the best, since the start
        self._best: collections.deque[tuple[float, float]] = collections.deque()  # (arrival, lag), lag increasing
        self._recent: collections.deque[tuple[float, float]] = collections.deque(maxlen=2000)  # (arrival, excess)

    def arrived(self, stamp: float, arrival: float) -> None:
        """One command stamped ``stamp`` (sender's wall clock, s) that arrived at ``arrival`` (wall clock, s)."""
        lag = arrival - stamp
        with self._lock:
            best = self._best
            while best and best[-1][1] >= lag:  # a monotonic deque: the window's minimum at its left
                best.pop()
            best.append((arrival, lag))
            while best[0][0] < arrival - DELAY_WINDOW:
                best.popleft()
            excess = lag - best[0][1]
            if excess > LATE_COMMAND:
                self.late += 1
            self._recent.append((arrival, excess))

    def max_ms(self, now: float) -> float:
        """The largest excess over the last second before ``now`` (wall clock, s), ms (0 with none)."""
        with self._lock:
            recent = [e for t, e in self._recent if now - t <= 1.0]
        return 1000.0 * max(recent) if recent else 0.0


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
        self.delays = DeliveryDelays()  # servo_cp's, for sim/status

    def drop(self, topic: str, reason: str) -> None:
        """Count a malformed message on ``topic`` and log why (rate-limited)."""
        n = self.dropped.bump(topic)
        self.warn.warn(topic, "dropped malformed %s on %s (%d so far): %s", topic, self._key(topic), n, reason)

    def _decode_pose(self, sample, topic: str) -> np.ndarray | None:
        arrival = time.time()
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
        if topic == keys.SERVO_CP and math.isfinite(msg.stamp):
            with self._lock:
                self.delays.arrived(msg.stamp, arrival)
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
