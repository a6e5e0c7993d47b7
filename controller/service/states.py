"""The controller's state machine: the states, what is in progress, and the transitions.

The states, as ``controller/status`` and the log show them (:class:`State`, a ``str`` enum):

* ``idle``     no goal yet;
* ``moving``   a goal accepted: its nominal rolls out, or setpoints stream toward it;
* ``holding``  at the goal (or the goal was where the tool already was): the arm holds;
* ``stopped``  with the reason: a goal rejected, a motion stopped (a new goal is needed), or a
  motion paused (protective stop, perception; it resumes by itself);
* ``fault``    an internal error in a tick (a new goal tries again).

The transitions (:class:`StateMachine`)::

    any     --reject-->  stopped   a goal that cannot be reached; nothing in progress
    any     --hold---->  holding   a goal where the tool already is
    any     --plan---->  moving    a goal accepted (a stream in progress keeps going)
    moving  --start--->  moving    the nominal is ready: the motion starts
    moving  --resume-->  moving    setpoints stream from rest (first, or after a pause)
    moving  --pause--->  stopped   the motion is kept and resumes when its cause is gone
    moving  --arrive-->  holding   at the goal, at rest
    any     --stop---->  stopped   the motion is dropped: a new goal is needed
    any     --fault--->  fault     the motion is dropped after an internal error

A **pause**, a **stop** or a **reject** that ends a stream in progress starts a controlled stop
(:class:`~.brake.Brake`, ``brake``): the tick then sends the brake's points until the commanded
velocity is zero. A stop for an arm problem (``stop(..., brake=False)``: a stale ``measured_cp``, an
arm not ENABLED/homed or busy) and a fault end the stream, and any brake in progress, at once
(:meth:`StateMachine.cut_brake`).
"""

from __future__ import annotations

import logging
from enum import StrEnum

import numpy as np
from wary.controller.obstacles.claims import GoalClaim
from wary.controller.problem.arrival import obstacle_fade
from wary.controller.service.brake import Brake
from wary.controller.service.goals import fmt_mm
from wary.controller.service.motion import Motion, PendingGoal, Stream
from wary.controller.skill import Rollout

log = logging.getLogger("wary.service")


class State(StrEnum):
    """The controller's state; its value is the string ``controller/status`` and the log show."""

    IDLE = "idle"
    MOVING = "moving"
    HOLDING = "holding"
    STOPPED = "stopped"
    FAULT = "fault"


IDLE, MOVING, HOLDING, STOPPED, FAULT = State.IDLE, State.MOVING, State.HOLDING, State.STOPPED, State.FAULT
STATES = tuple(State)


class StateMachine:
    """The state with its reason, what is in progress, and the transitions between states.

    In progress: ``pending`` (an accepted goal whose nominal rolls out), ``motion`` (toward the
    goal), ``stream`` (setpoints streaming without a break; None while planning, paused or stopped).
    ``arrived`` is the motion that reached the goal and ``time_to_goal`` its time (s), for the status.
    ``changes`` is bumped on everything the node should publish.

    Parameters
    ----------
    counts: the controller's event counts; the transitions bump ``rejected``, ``stops``, ``pauses``,
        ``faults`` and ``arrivals``.
    """

    def __init__(self, counts: dict[str, int]):
        self.counts = counts
        self.state = State.IDLE
        self.reason = ""
        self.changes = 0
        self.pending: PendingGoal | None = None
        self.motion: Motion | None = None
        self.stream: Stream | None = None
        self.arrived: Motion | None = None
        self.time_to_goal: float | None = None
        self.brake: Brake | None = None  # the controlled stop in progress (or the last one, done)

    @property
    def braking(self) -> bool:
        """True while a controlled stop sends its points."""
        return self.brake is not None and not self.brake.done and not self.brake.cut_short

    @property
    def busy(self) -> bool:
        """True while a nominal rolls out, a motion is under way or setpoints stream."""
        return self.motion is not None or self.pending is not None or self.stream is not None

    def changed(self) -> None:
        """Something the status shows changed besides the state (a goal, a model, a clock jump)."""
        self.changes += 1

    def enter(self, state: State, reason: str = "") -> None:
        """Go to ``state`` with ``reason``: logged when the state changes or a reason is given."""
        if state != self.state or reason != self.reason:
            if state != self.state or reason:
                log.info("%s%s", state, f": {reason}" if reason else "")
            self.state, self.reason = state, reason
            self.changes += 1

    def _end_stream(self, reason: str, brake: bool = True) -> None:
        """End the stream in progress: with ``brake``, by a controlled stop from its last command."""
        st = self.stream
        if st is None:
            return
        self.stream = None
        lim = st.limiter
        if not brake or lim.c1 is None or self.braking:
            return
        orientation = self.motion.orientation if self.motion is not None else np.array([0.0, 0.0, 0.0, 1.0])
        self.brake = Brake.start(lim.c1, lim.v1, lim.T1, lim.limits, st.z, orientation, reason)
        if self.brake.done:
            return
        self.counts["brakes"] += 1
        log.info("braking from %.0f mm/s at %.2f m/s^2 (stop distance %.1f mm)", 1000 * self.brake.start_speed,
                 self.brake.decel, 1000 * self.brake.predicted_distance)

    def cut_brake(self, why: str) -> None:
        """End a brake in progress at once (``why``: the arm cannot be commanded); its last point stays sent."""
        if self.braking:
            self.brake.cut_short = why
            log.warning("brake cut short: %s", why)
            self.changes += 1

    def _drop(self, reason: str = "", brake: bool = True) -> None:
        self._end_stream(reason, brake)
        self.motion = None
        self.pending = None

    # ------------------------------------------------------------------------------ a new goal

    def new_goal(self) -> None:
        """A goal arrived: its time to goal is unknown and the last arrival is no longer shown."""
        self.time_to_goal = None
        self.arrived = None
        self.changes += 1

    def reject(self, why: str) -> None:
        """The goal cannot be reached (``why``): nothing is in progress any more."""
        self.counts["rejected"] += 1
        self._drop(f"goal rejected: {why}")
        self.enter(State.STOPPED, f"goal rejected: {why}")

    def hold(self) -> None:
        """The goal is where the tool already is (no stream in progress): nothing to do."""
        self.motion = None
        self.pending = None
        self.time_to_goal = 0.0
        self.enter(State.HOLDING)

    def plan(self, pending: PendingGoal) -> None:
        """A goal is accepted and its nominal requested; a stream in progress keeps going meanwhile."""
        self.pending = pending
        self.enter(State.MOVING)

    def start(self, nominal: Rollout, claims: tuple[GoalClaim, ...] = ()) -> Motion:
        """The pending goal's ``nominal`` is ready: its motion starts (and keeps the replaced one's distances).

        ``claims``: the obstacles whose reach covers the goal (said in the log and the status).
        """
        pg, previous = self.pending, self.motion
        self.pending = None
        self.motion = Motion(pg.goal, pg.goal_base, pg.start, nominal, pg.duration, pg.accepted_at, pg.orientation,
                             min_distance={} if previous is None else previous.min_distance,
                             fade=obstacle_fade(nominal.t.shape[0], float(nominal.t[1] - nominal.t[0])),
                             claims=tuple(claims))
        for c in claims:
            log.warning("goal %s: %s", fmt_mm(pg.goal), c.describe())
        if self.stream is not None:
            self.stream.U = np.zeros_like(self.stream.U)  # the old plan chased the old goal
        return self.motion

    # ------------------------------------------------------------------------------ the motion

    def resume(self, stream: Stream) -> None:
        """Setpoints stream from rest (the motion's first, or after a pause)."""
        self.stream = stream
        if self.motion.paused:
            log.info("path clear: resuming")
            self.motion.paused = ""
        self.enter(State.MOVING)

    def pause(self, reason: str) -> None:
        """Stop streaming but keep the motion: it resumes, from rest, once ``reason`` is gone."""
        mo = self.motion
        assert mo is not None
        if not mo.paused:
            self.counts["pauses"] += 1
        mo.paused = reason
        self._end_stream(reason)
        self.enter(State.STOPPED, reason)

    def arrive(self, now: float) -> None:
        """At the goal at time ``now`` (s): streaming ends and the arm holds."""
        mo = self.motion
        self.time_to_goal = now - mo.accepted_at
        self.counts["arrivals"] += 1
        self.stream = None
        self.arrived = mo
        self.motion = None
        log.info("at the goal after %.2f s", self.time_to_goal)
        self.enter(State.HOLDING)

    def stop(self, reason: str, brake: bool = True) -> None:
        """Drop the motion for ``reason``: a new goal is needed. A stream in progress brakes (with ``brake``)
        or ends at once (and so does a brake in progress)."""
        if not brake:
            self.cut_brake(reason)
        self._drop(reason, brake)
        self.counts["stops"] += 1
        self.enter(State.STOPPED, reason)

    def fault(self, reason: str) -> None:
        """Drop everything after an internal error (``reason``): no brake, the stream ends at once."""
        self.cut_brake(reason)
        self._drop(reason, brake=False)
        self.counts["faults"] += 1
        self.enter(State.FAULT, reason)
