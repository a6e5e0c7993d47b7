"""Latest-sample holders that the Zenoh callbacks write and the control loop reads.

Each callback takes its arrival time (receiver's monotonic clock) first, decodes the payload (a
``scene/obstacles`` message with the compiled reader of :mod:`wary.controller.wire.detections`,
at most ``max_detections`` of its detections: the rest are counted and never read),
checks it (a frame other than ``<arm>_base`` or none is refused), passes its stamp through the
topic's :class:`~.freshness.StampFilter` (zero stamps, duplicates, out-of-order samples and
suspected clock jumps are dropped; see :mod:`.freshness`), and stores the newest valid sample
under a lock; nothing else happens in a callback. A payload that fails is dropped and counted
per key and per reason, never raised. A new ``measured_cp`` sets :attr:`Inbox.wake`, which the
loop waits on.

What the controller (:mod:`.control`) is told besides the samples:

* ``perception_ok`` is False from a malformed ``scene/obstacles`` message until the next valid
  one, and while that stream is in doubt (a suspected clock jump): the motion pauses;
* ``arm_doubt`` says why ``operating_state`` is in doubt: the arm cannot be commanded then;
* ``clock_jump`` is the newest confirmed clock jump of an arm stream (``measured_cp``,
  ``operating_state``): a motion in progress stops on a new one.

**Goals before the arm is known.** A goal that arrives before the arm's first ``measured_cp`` and
``operating_state`` (a controller just started; the arm publishes its state at 1 Hz) is held back
from the loop (:meth:`Inbox.snapshot`) until both have arrived and ``measured_cp`` has been
streaming for :data:`ARM_SETTLE` s without a gap longer than ``late_after`` (an arm that has just
come up, like ``wary sim``, sends a first pose and then stalls for most of a second while it warms
up: a motion started on that first pose would stop on a stale state), then handed over as if it had
just arrived; after ``arm_wait`` seconds it is handed over anyway, and the controller rejects it
with the missing input as the reason. While held it is shown in the status
(``inputs.goal.waiting``). Once the arm has been there, goals pass at once, whatever happens to
the arm later (a stale arm then stops or refuses a goal as before).

A confirmed jump on ``controller/goal`` or ``scene/obstacles`` is only counted and reported.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import Counter
from dataclasses import dataclass

import numpy as np
from wary.controller.service.freshness import (
    ACCEPT_JUMP,
    DROPPED,
    DUPLICATE,
    INVALID,
    OUT_OF_ORDER,
    SUSPECT,
    StampFilter,
)
from wary.controller.service.inputs import ArmSample, ClockJumpEvent, DetectionsSample, GoalSample, Inputs, PoseSample
from wary.controller.wire import codec
from wary.controller.wire.counters import Counters
from wary.controller.wire.detections import decode_detection_table
from wary.controller.wire.errors import DecodeError

log = logging.getLogger("wary.service")

MEASURED_CP, OPERATING_STATE, OBSTACLES, GOAL = "measured_cp", "operating_state", "obstacles", "goal"
TOPICS = (MEASURED_CP, OPERATING_STATE, OBSTACLES, GOAL)
ARM_TOPICS = (MEASURED_CP, OPERATING_STATE)
WARN_PERIOD = 1.0  # s between drop warnings per topic and reason
ARM_SETTLE = 0.2  # s of a steady measured_cp stream before a held goal is handed over

#: consecutive samples on a new clock that confirm a jump, per topic: a few 2 ms samples of the
#: arm's pose; two of the sparse ones (operating_state at 1 Hz, obstacles at 10 Hz, goals)
CONFIRM = {MEASURED_CP: 3, OPERATING_STATE: 2, OBSTACLES: 2, GOAL: 2}

REASONS = {INVALID: "invalid stamp (zero, negative or not finite)", DUPLICATE: "duplicate stamp",
           OUT_OF_ORDER: "out of order (older than the newest)", SUSPECT: "suspected clock jump"}


@dataclass(frozen=True)
class FreshnessOptions:
    """The stamp filters' parameters (see :class:`~.freshness.StampFilter`): ``jump`` s, ``late_after`` s."""

    jump: float = 1.0
    late_after: float = 0.05


class Inbox:
    """The newest valid sample of every input, and counts of received and dropped messages.

    Parameters
    ----------
    frame_id: the arm's base frame name (``PSM1_base``); poses in another frame are dropped.
    keys: topic -> Zenoh key, for the log messages.
    options: the stamp filters' parameters.
    arm_wait: s a goal is held for the arm's first ``measured_cp`` and ``operating_state`` (see the module doc).
    max_detections: the most detections read of one ``scene/obstacles`` message (the rest are counted
        in ``truncated_messages`` and ``truncated_detections`` and never read).
    """

    def __init__(self, frame_id: str, keys: dict[str, str] | None = None, options: FreshnessOptions | None = None,
                 arm_wait: float = 2.0, max_detections: int = 1000):
        opt = options or FreshnessOptions()
        self.max_detections = int(max_detections)
        self.truncated_messages = 0
        self.truncated_detections = 0
        self.frame_id = frame_id
        self.arm_wait = float(arm_wait)
        self._gap = opt.late_after  # s: a longer silence of measured_cp restarts its steady stream
        self._steady_since: float | None = None  # arrival of the first measured_cp of the current steady stream
        self._arm_seen = False  # the arm's state and a steady stream have been there once (start-up is over)
        self._released: GoalSample | None = None  # the newest goal handed to the loop
        self._waiting: dict | None = None  # the goal held for the arm's first state, for the status
        self.keys = keys or {t: t for t in TOPICS}
        self.received = Counters(TOPICS)
        self.dropped = Counters(TOPICS)
        self.reasons: dict[str, Counter] = {t: Counter() for t in TOPICS}
        self.filters = {t: StampFilter(opt.jump, CONFIRM[t], late_after=opt.late_after) for t in TOPICS}
        self.wake = threading.Event()
        self._lock = threading.Lock()
        self._pose: PoseSample | None = None
        self._arm: ArmSample | None = None
        self._obstacles: DetectionsSample | None = None
        self._goal: GoalSample | None = None
        self._malformed_obstacles = False
        self._clock_jump: ClockJumpEvent | None = None
        self._jump_seq = 0
        self.pose_seq = 0
        self._obstacles_seq = 0
        self._goal_seq = 0
        self.held_goal: dict | None = None  # the last goal dropped by its stamp, for the status
        self._warned: dict[tuple[str, str], float] = {}

    # ------------------------------------------------------------------------------ callbacks

    def _drop(self, topic: str, reason: str, detail: str = "") -> None:
        n = self.dropped.bump(topic)
        with self._lock:
            self.reasons[topic][reason] += 1
        now = time.monotonic()
        if now - self._warned.get((topic, reason), -np.inf) >= WARN_PERIOD:
            self._warned[(topic, reason)] = now
            log.warning("dropped %s %s (%d so far): %s", reason, self.keys.get(topic, topic), n, detail or reason)

    def _frame_ok(self, topic: str, frame_id: str) -> bool:
        if frame_id in ("", self.frame_id):
            return True
        self._drop(topic, "wrong frame", f"frame_id {frame_id!r}, expected {self.frame_id!r}")
        return False

    def _filtered(self, topic: str, stamp: float, arrival: float, store, detail: str = "") -> str:
        """"" when the stamp passes the topic's filter, after ``store()`` ran under the same lock (so
        two callback threads cannot store out of order); else the reason it was dropped (counted here)."""
        with self._lock:
            f = self.filters[topic]
            verdict = f.check(stamp, arrival)
            doubt = f.doubt()
            if verdict not in DROPPED:
                store()
            if verdict == ACCEPT_JUMP:
                j = f.last_jump()
                if topic in ARM_TOPICS:
                    self._jump_seq += 1
                    self._clock_jump = ClockJumpEvent(self.keys.get(topic, topic), j.offset_s, arrival,
                                                      self._jump_seq)
        if verdict == ACCEPT_JUMP:
            log.warning("%s: the sender's clock jumped by %+.3f s (%d samples in a row agree); re-baselined",
                        self.keys.get(topic, topic), j.offset_s, f.confirm)
        if verdict not in DROPPED:
            return ""
        reason = REASONS[verdict]
        self._drop(topic, reason, f"stamp {stamp:.6f}{detail}" + (f"; {doubt}" if doubt else ""))
        return reason

    def on_measured_cp(self, sample) -> None:
        arrival = time.monotonic()
        self.received.bump(MEASURED_CP)
        try:
            msg = codec.decode_pose_stamped(sample.payload.to_bytes())
        except DecodeError as exc:
            return self._drop(MEASURED_CP, "malformed", str(exc))
        except Exception as exc:  # never let a callback raise
            return self._drop(MEASURED_CP, "malformed", f"{type(exc).__name__}: {exc}")
        if not self._frame_ok(MEASURED_CP, msg.frame_id):
            return None
        def store() -> None:
            self.pose_seq += 1
            if self._pose is None or arrival - self._pose.arrival > self._gap:
                self._steady_since = arrival
            self._pose = PoseSample(msg.position, msg.orientation, msg.stamp, arrival, self.pose_seq)

        if not self._filtered(MEASURED_CP, msg.stamp, arrival, store):
            self.wake.set()
        return None

    def on_operating_state(self, sample) -> None:
        arrival = time.monotonic()
        self.received.bump(OPERATING_STATE)
        try:
            msg = codec.decode_operating_state(sample.payload.to_bytes())
        except Exception as exc:
            return self._drop(OPERATING_STATE, "malformed", str(exc))
        def store() -> None:
            self._arm = ArmSample(str(msg.state), bool(msg.is_homed), bool(msg.is_busy), arrival)

        self._filtered(OPERATING_STATE, msg.stamp, arrival, store, f" ({msg.state})")
        return None

    def on_operating_state_answer(self, sample) -> None:
        """An answer to the node's start-up query for ``operating_state``: used only while no state has
        arrived, and kept out of the stamp filter (which judges the published stream), so that an
        answer and a publication crossing each other are neither a duplicate nor out of order."""
        arrival = time.monotonic()
        try:
            msg = codec.decode_operating_state(sample.payload.to_bytes())
        except Exception as exc:
            return self._drop(OPERATING_STATE, "malformed", f"answer to the start-up query: {exc}")
        if not (math.isfinite(msg.stamp) and msg.stamp > 0):
            return self._drop(OPERATING_STATE, REASONS[INVALID], "answer to the start-up query")
        self.received.bump(OPERATING_STATE)
        with self._lock:
            if self._arm is None:
                self._arm = ArmSample(str(msg.state), bool(msg.is_homed), bool(msg.is_busy), arrival)
        return None

    def on_obstacles(self, sample) -> None:
        arrival = time.monotonic()
        self.received.bump(OBSTACLES)
        try:
            table = decode_detection_table(sample.payload.to_bytes(), self.max_detections)
        except Exception as exc:
            with self._lock:
                self._malformed_obstacles = True
            return self._drop(OBSTACLES, "malformed", str(exc))
        if not self._frame_ok(OBSTACLES, table.frame_id):
            with self._lock:
                self._malformed_obstacles = True
            return None
        if table.truncated:
            self._truncate(table)
        def store() -> None:
            self._obstacles_seq += 1
            self._obstacles = DetectionsSample((), arrival, self._obstacles_seq, table)
            self._malformed_obstacles = False

        self._filtered(OBSTACLES, table.stamp, arrival, store)
        return None

    def _truncate(self, table) -> None:
        """A message beyond ``max_detections``: its first ones are kept, the rest dropped unread (counted)."""
        with self._lock:
            self.truncated_messages += 1
            self.truncated_detections += table.truncated
            n = self.truncated_messages
        now = time.monotonic()
        if now - self._warned.get((OBSTACLES, "truncated"), -np.inf) >= WARN_PERIOD:
            self._warned[(OBSTACLES, "truncated")] = now
            log.warning("%s: a message of %d detections, more than --max-detections %d: the first %d kept, "
                        "%d dropped unread (%d such messages so far)", self.keys.get(OBSTACLES, OBSTACLES),
                        table.total, self.max_detections, len(table), table.truncated, n)

    def on_goal(self, sample) -> None:
        arrival = time.monotonic()
        self.received.bump(GOAL)
        try:
            msg = codec.decode_pose_stamped(sample.payload.to_bytes())
        except Exception as exc:
            return self._drop(GOAL, "malformed", str(exc))
        if not self._frame_ok(GOAL, msg.frame_id):
            return None
        p = [round(float(v), 6) for v in msg.position]
        def store() -> None:
            self._goal_seq += 1
            self._goal = GoalSample(msg.position, arrival, self._goal_seq)
            self.held_goal = None

        why = self._filtered(GOAL, msg.stamp, arrival, store, f" (goal {p})")
        if why:
            with self._lock:
                self.held_goal = {"position": p, "stamp": msg.stamp, "reason": why,
                                  "doubt": self.filters[GOAL].doubt()}
        return None

    # ------------------------------------------------------------------------------ the loop's side

    @property
    def arm_state_missing(self) -> bool:
        """True until the first valid ``operating_state`` (the node asks the arm for it meanwhile)."""
        return self._arm is None

    def _steady(self, now: float | None) -> bool:
        """``measured_cp`` has been arriving for :data:`ARM_SETTLE` s, without a gap, up to ``now``."""
        return (self._pose is not None and now is not None and now - self._pose.arrival <= self._gap
                and now - self._steady_since >= ARM_SETTLE)

    def _goal_for_loop(self, now: float | None) -> GoalSample | None:
        """The goal the loop may see at ``now`` (s, monotonic; None: any goal at once); under the lock."""
        goal = self._goal
        if goal is None or goal is self._released:
            return self._released
        steady = self._arm_seen or self._steady(now)
        missing = [t for t, ok in ((MEASURED_CP, steady), (OPERATING_STATE, self._arm is not None)) if not ok]
        if not missing or now is None or now - goal.arrival >= self.arm_wait:
            self._released, self._waiting = goal, None
            return goal
        if self._waiting is None:
            log.info("goal %s held until the arm's first %s (at most %g s)",
                     [round(float(v), 4) for v in goal.position],
                     " and ".join(self.keys.get(t, t) for t in missing), self.arm_wait)
        self._waiting = {"position": [round(float(v), 6) for v in goal.position],
                         "waiting_for": [self.keys.get(t, t) for t in missing],
                         "waited_s": round(now - goal.arrival, 3), "arm_wait_s": self.arm_wait}
        return self._released

    def snapshot(self, now: float | None = None) -> Inputs:
        """The newest sample of every input, with the streams' doubts and the newest arm clock jump.

        ``now`` (s, monotonic): a goal that arrived before the arm's first state is held until then
        (at most ``arm_wait``, see the module doc); without it every goal is handed over at once.
        """
        with self._lock:
            if not self._arm_seen and self._arm is not None and self._steady(now):
                self._arm_seen = True  # start-up is over: from now on goals pass at once
            obstacle_doubt = self.filters[OBSTACLES].doubt()
            if self._malformed_obstacles:
                problem = "scene/obstacles: malformed message; waiting for a valid one"
            elif obstacle_doubt:
                problem = f"{self.keys[OBSTACLES]} in doubt: {obstacle_doubt}"
            else:
                problem = ""
            arm_doubt = self.filters[OPERATING_STATE].doubt()
            return Inputs(self._pose, self._arm, self._obstacles, self._goal_for_loop(now), not problem,
                          arm_doubt=f"{self.keys[OPERATING_STATE]} in doubt: {arm_doubt}" if arm_doubt else "",
                          perception_problem=problem, clock_jump=self._clock_jump)

    def freshness(self) -> dict:
        """Per topic: the stamp filter's summary (:meth:`~.freshness.StampFilter.summary`) and drops by reason."""
        with self._lock:
            out = {t: {**self.filters[t].summary(), "dropped": dict(self.reasons[t])} for t in TOPICS}
            out[GOAL]["held"] = self.held_goal
            out[GOAL]["waiting"] = self._waiting
        return out

