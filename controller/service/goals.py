"""Goals: the checks a new goal passes, and its nominal duration.

A goal (``controller/goal``, 3-D in ``PSM1_base``) is accepted when the goal and the tool are inside
the model's workspace and, for a planar model, both within ``plane_tolerance`` of the plane
(:func:`goal_problem`, :func:`tool_problem`; the arm's own state is :func:`.inputs.arm_problem`),
and the goal is outside every obstacle's keep-out (:func:`obstacle_problem`; a goal there could
only end in a protective stop short of it). A goal inside an obstacle's reach is accepted and
said (:func:`reach_claims`, :mod:`wary.controller.obstacles.claims`): the arrival fade
(:mod:`wary.controller.problem.arrival`) takes the tool there. Its nominal duration is the
model's demonstrated duration scaled by distance (:func:`nominal_duration`).
"""

from __future__ import annotations

import numpy as np
from wary.controller.model.types import Model
from wary.controller.obstacles.claims import GoalClaim, refusal
from wary.controller.problem.limits import Limits
from wary.controller.service.frames import TaskFrame
from wary.controller.service.perception import ObstacleTracker
from wary.controller.service.settings import ServiceSettings

WORKSPACE_SLACK = 0.001  # m: the tool may start this far outside the workspace box


def nominal_duration(model: Model, start: np.ndarray, goal: np.ndarray, min_duration: float) -> float:
    """The nominal motion's duration, s: the model's duration scaled by distance.

    ``T = model.duration * |goal - start| / |demo goal - demo start|``, at least ``min_duration``:
    a new goal keeps the demonstrated speed (the DMP's similarity correction scales the shape the
    same way).

    Parameters
    ----------
    model: a :class:`wary.controller.model.types.Model`.
    start, goal: (d,) m, task coordinates.
    min_duration: the shortest nominal motion, s.
    """
    span = float(np.linalg.norm(np.asarray(model.skill.goal) - np.asarray(model.skill.start)))
    if span < 1e-6:
        return float(model.duration)
    return max(float(min_duration), float(model.duration) * float(np.linalg.norm(goal - start)) / span)


def fmt_mm(p: np.ndarray) -> str:
    """A point (d,) m as ``(x, y) mm`` with one decimal, for messages."""
    return "(" + ", ".join(f"{1000 * v:.1f}" for v in p) + ") mm"


def _outside(what: str, p: np.ndarray, limits: Limits) -> str:
    return (f"{what} {fmt_mm(p)} is outside the model's workspace "
            f"[{fmt_mm(limits.lower)}, {fmt_mm(limits.upper)}] (task coordinates)")


def goal_problem(frame: TaskFrame, limits: Limits, goal_base: np.ndarray, settings: ServiceSettings) -> str:
    """Why the goal cannot be reached ("" if it can): off the task plane, or outside the workspace.

    Parameters
    ----------
    frame: the task frame; limits: the model's limits (workspace box, task coordinates).
    goal_base: (3,) m, the goal in the base frame.
    settings: the service's options (``plane_tolerance``, ``plane_origin``).
    """
    off = frame.off_plane(goal_base)
    if off > settings.plane_tolerance:
        return (f"the goal is {1000 * off:.1f} mm off the task plane z = {1000 * frame.plane_z:.1f} mm "
                f"(plane_origin {list(settings.plane_origin)})")
    goal = frame.to_task(goal_base)
    if not limits.contains(goal):
        return _outside("the goal", goal, limits)
    return ""


def tool_problem(frame: TaskFrame, limits: Limits, tool_base: np.ndarray, start: np.ndarray,
                 plane_tolerance: float) -> str:
    """Why a motion cannot start from the tool ("" if it can): off the task plane, or outside the workspace.

    Parameters
    ----------
    frame: the task frame; limits: the model's limits.
    tool_base: (3,) m, the measured tool position in the base frame.
    start: (d,) m, where the motion starts in task coordinates (the last command while streaming).
    plane_tolerance: m, how far off the plane a planar task accepts the tool.
    """
    off = frame.off_plane(tool_base)
    if off > plane_tolerance:
        return (f"the tool is {1000 * off:.1f} mm off the task plane z = {1000 * frame.plane_z:.1f} mm; "
                "move it onto the plane first")
    if not limits.contains(start, WORKSPACE_SLACK):
        return _outside("the tool", start, limits)
    return ""


def obstacle_problem(tracker: ObstacleTracker, goal: np.ndarray, Q: np.ndarray) -> str:
    """Why the goal (d,) m cannot be reached because of an obstacle ("" if it can): inside a keep-out.

    ``tracker``: the obstacles now (every detection read whose reach covers the goal, culled or not);
    ``Q`` (d, d) the tracking weight, 1/m^2.
    """
    return refusal(list(tracker.goal_claims(goal, Q)))


def reach_claims(tracker: ObstacleTracker, goal: np.ndarray, Q: np.ndarray) -> tuple[GoalClaim, ...]:
    """The obstacles whose reach covers the goal (d,) m: the tool will end closer to them than their class keeps.

    Call it with the obstacles oriented along the motion's nominal (``tracker.orient``).
    """
    return tuple(c for c in tracker.goal_claims(goal, Q) if not c.keepout)
