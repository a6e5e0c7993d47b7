"""The controller's inputs: the newest sample of every stream, as the inbox hands them over.

Every sample carries its ``arrival`` time on the receiver's monotonic clock (s): the controller
reads no clock of its own. :func:`arm_problem` says whether these inputs allow commanding the arm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from wary.controller.wire.codec import Detection
from wary.controller.wire.detections import DetectionTable


@dataclass(frozen=True)
class PoseSample:
    """A ``measured_cp``: position (3,) m and orientation (4,) xyzw in the base frame.

    ``stamp`` is the sender's clock (s); ``arrival`` the receiver's monotonic clock (s); ``seq``
    counts valid samples.
    """

    position: np.ndarray
    orientation: np.ndarray
    stamp: float
    arrival: float
    seq: int


@dataclass(frozen=True)
class ArmSample:
    """An ``operating_state``: CRTK state, homed, busy; ``arrival`` s (monotonic)."""

    state: str
    is_homed: bool
    is_busy: bool
    arrival: float


@dataclass(frozen=True)
class DetectionsSample:
    """A ``scene/obstacles`` message: detections (3-D, base frame), ``arrival`` s, ``seq``.

    The inbox gives the decoded ``table`` (:class:`~wary.controller.wire.detections.DetectionTable`,
    at most ``max_detections`` rows) and no ``detections``; tests and scripts may give either.
    """

    detections: tuple[Detection, ...]
    arrival: float
    seq: int
    table: DetectionTable | None = None

    def as_table(self) -> DetectionTable:
        """The detections as a table (the inbox's own, or built from ``detections``)."""
        return self.table if self.table is not None else DetectionTable.of(self.detections)


@dataclass(frozen=True)
class GoalSample:
    """A ``controller/goal``: position (3,) m in the base frame, ``arrival`` s, ``seq``."""

    position: np.ndarray
    arrival: float
    seq: int


@dataclass(frozen=True)
class ClockJumpEvent:
    """A confirmed jump of an arm stream's clock (:mod:`.freshness`): the key, by how much (s, +:
    forward), its ``arrival`` (s, monotonic) and ``seq`` (counts jumps of all arm streams from 1)."""

    key: str
    offset_s: float
    arrival: float
    seq: int


@dataclass(frozen=True)
class Inputs:
    """The newest sample of every input (None: none yet).

    ``perception_ok`` is False from a malformed ``scene/obstacles`` message until the next valid
    one, and while that stream is in doubt; ``perception_problem`` says why. ``arm_doubt`` (not
    empty) says why ``operating_state`` cannot be trusted now (a suspected clock jump): the arm is
    not commanded then. ``clock_jump`` is the newest confirmed clock jump of an arm stream: a new
    one stops a motion in progress (see :mod:`.inbox`).
    """

    pose: PoseSample | None = None
    arm: ArmSample | None = None
    obstacles: DetectionsSample | None = None
    goal: GoalSample | None = None
    perception_ok: bool = True
    arm_doubt: str = ""
    perception_problem: str = ""
    clock_jump: ClockJumpEvent | None = None


def arm_problem(inp: Inputs, now: float, stale_after: float) -> str:
    """Why the arm cannot be commanded now ("" if it can).

    Parameters
    ----------
    inp: the newest inputs.
    now: the current time, s (the receiver's monotonic clock).
    stale_after: s without a ``measured_cp`` after which the arm's state is stale.
    """
    if inp.pose is None:
        return "no measured_cp received yet"
    age = now - inp.pose.arrival
    if age > stale_after:
        return f"arm state stale: no measured_cp for {1000 * age:.0f} ms"
    if inp.arm is None:
        return "no operating_state received yet"
    if inp.arm_doubt:
        return inp.arm_doubt
    if inp.arm.state != "ENABLED":
        return f"arm is {inp.arm.state}"
    if not inp.arm.is_homed:
        return "arm is not homed"
    if inp.arm.is_busy:
        return "arm is busy (a move or homing is in progress)"
    return ""
