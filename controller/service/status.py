"""The controller's part of the ``controller/status`` JSON document (plain JSON types; distances m, times s).

:func:`controller_status` reads the controller's parts and writes nothing; the node adds the loop
figures, the inputs' counts and freshness, the model directory, ``seq`` and ``stamp``
(:meth:`.node.ServiceNode.status`).
"""

from __future__ import annotations

import numpy as np
from wary.controller.service.frames import TaskFrame
from wary.controller.service.inputs import ArmSample
from wary.controller.service.motion import Motion
from wary.controller.service.perception import ObstacleTracker
from wary.controller.service.pipeline import TickPipeline
from wary.controller.service.states import StateMachine


def _floats(p) -> list[float] | None:
    return None if p is None else [float(v) for v in p]


def _rounded(value: float | None, digits: int = 4) -> float | None:
    return None if value is None else round(value, digits)


def _finite(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def controller_status(machine: StateMachine, pipeline: TickPipeline, *, goal_base: np.ndarray | None,
                      goal_task: np.ndarray | None, position: np.ndarray | None, arm: ArmSample | None,
                      arm_problem: str, pose_age: float, last_clock_jump: dict | None, model_info: dict | None,
                      model_pending: bool) -> dict:
    """The state, goal, motion, arm, plan, model, counts, servo lag and obstacles, in this order.

    Parameters
    ----------
    machine: the state machine (state, reason, what is in progress, the counts).
    pipeline: the tick pipeline (the model's runtime, the last plan's figures, the servo lag).
    goal_base, goal_task: the last goal, (3,) m in the base frame and (d,) m in task coordinates.
    position: (3,) m, the last measured tool position (base frame); arm: the last ``operating_state``.
    arm_problem: why the arm cannot be commanded ("" if it can); pose_age: s since the last ``measured_cp``.
    last_clock_jump: the last confirmed clock jump of an arm stream (key, offset_s, seq).
    model_info, model_pending: what the node says about the loaded model; whether another waits.
    """
    rt = pipeline.rt
    mo = machine.motion if machine.motion is not None else machine.arrived
    m = None if position is None else rt.frame.to_task(position)
    return {
        "state": machine.state.value,
        "reason": machine.reason,
        "goal": _floats(goal_base),
        "distance_to_goal_m": None if (m is None or goal_task is None)
        else float(np.linalg.norm(m - goal_task)),
        "position": _floats(position),
        "progress_s": None if mo is None else round(mo.progress, 4),
        "duration_s": None if mo is None else round(mo.duration, 4),
        "time_to_goal_s": _rounded(machine.time_to_goal),
        "goal_within_reach": [] if mo is None else [
            {"label": c.label, "class": c.cls, "distance_m": round(c.distance, 6), "kept_m": round(c.kept, 6)}
            for c in mo.claims],
        "arm": None if arm is None else {"state": arm.state, "is_homed": arm.is_homed, "is_busy": arm.is_busy},
        "arm_problem": arm_problem,
        "measured_cp_age_ms": None if not np.isfinite(pose_age) else round(1000 * pose_age, 2),
        "planning": machine.pending is not None,
        "iterations": int(pipeline.last_iterations),
        "plan_min_clearance_m": _finite(pipeline.last_min_clearance),
        "predicted_contact": pipeline.predicted_contact,
        "braking": machine.braking,
        "brake": None if machine.brake is None else machine.brake.status(),
        "last_clock_jump": last_clock_jump,
        "model_loaded": model_info,
        "model_pending": model_pending,
        "counts": dict(machine.counts),
        "servo_lag": {"in_use_ms": round(1000 * pipeline.lag_in_use, 2), "adapt": pipeline.settings.adapt_lag,
                      **pipeline.lag.summary()},
        "obstacles": obstacles_status(rt.tracker, rt.frame, m, mo),
    }


def obstacles_status(tracker: ObstacleTracker, frame: TaskFrame, m: np.ndarray | None,
                     motion: Motion | None) -> list[dict]:
    """Every tracked obstacle: id, label, class, base-frame position (3,) m, distance and clearance.

    Parameters
    ----------
    tracker: the obstacles; frame: the task frame.
    m: (d,) m, the measured tool position in task coordinates (None: none yet).
    motion: the motion in progress or the last that arrived (its smallest distance per obstacle), or None.
    """
    tracked = tracker.obstacles()
    clear = tracker.clearances(m) if (m is not None and tracked) else np.full(len(tracked), np.nan)
    out = []
    for o, c in zip(tracked, clear, strict=True):
        out.append({
            "id": o.key, "label": o.label, "class": o.cls,
            "position": _floats(frame.to_base(o.position)),
            "orientation": _floats(o.orientation),
            "distance_m": None if m is None else float(np.linalg.norm(m - o.position)),
            "min_distance_m": None if motion is None or o.key not in motion.min_distance
            else motion.min_distance[o.key],
            "clearance_m": None if not np.isfinite(c) else float(c),
        })
    return out
