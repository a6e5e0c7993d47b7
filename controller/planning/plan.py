"""``wary plan``: run the learned closed-loop controller on the model dynamics for one scene.

The nominal skill is rolled out from the scene's start to its goal over its duration (the
model's demonstrated duration if the scene gives none); the MPC then follows it in closed loop
with one reward term per obstacle, each from the obstacle's class (the model's learned class,
else a built-in or plugin class, else the default class with a warning). When every obstacle uses
the centre feature (as learned classes do) this is exactly the compiled loop that IOC fitted;
otherwise features are linearised once per step from the previous plan (shape-aware,
:mod:`wary.controller.obstacles.terms`).

**Until it settles.** The loop runs past the nominal's end until the tool is at the goal and at
rest (within :data:`~wary.controller.problem.arrival.GOAL_TOLERANCE`, slower than
:data:`~wary.controller.problem.arrival.ARRIVAL_SPEED`): that is the arrival time. It stops
earlier, *settled* short, after :data:`~wary.controller.problem.arrival.SETTLED_TIME` at rest
elsewhere once the obstacle terms have faded out, and at the latest after ``max_time`` (default
:data:`MAX_TIME_FACTOR` nominal durations; an arrival counts from the nominal's end, so a
``max_time`` shorter than the nominal always ends in ``timeout``). The obstacle terms fade out over
:data:`~wary.controller.problem.arrival.FADE_TIME` after the nominal's end
(:mod:`wary.controller.problem.arrival`), so a goal outside every keep-out is always reached.

**Up front**, as ``wary run`` does with a goal: a goal outside the model's workspace box, or inside
an obstacle's keep-out (:mod:`wary.controller.obstacles.claims`), is *rejected* and not planned; a
goal inside an obstacle's reach (closer than its class keeps) is planned and reported
(:attr:`Plan.claims`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from wary.controller.base.errors import InputError
from wary.controller.formats.scene import Scene
from wary.controller.model.types import Model
from wary.controller.mpc.closed_loop import Trajectory, run, run_static
from wary.controller.mpc.ilqr_solver import ILQRSolver
from wary.controller.mpc.receding import RecedingHorizon, reference_window
from wary.controller.obstacles.claims import GoalClaim, goal_claims, refusal
from wary.controller.obstacles.terms import HorizonObstacles, SceneObstacle
from wary.controller.problem.arrival import FADE_TIME, SETTLED_TIME, ArrivalTest, obstacle_fade
from wary.controller.problem.limits import Limits
from wary.controller.problem.reward import KIND_QUADRATIC
from wary.controller.skill import Rollout
from wary.obstacle_classes.catalogue import ClassCatalogue, load_catalogue

MAX_TIME_FACTOR = 3.0  # default max_time: this many nominal durations

ARRIVED, SETTLED, TIMEOUT, REJECTED = "arrived", "settled", "timeout", "rejected"


@dataclass(frozen=True)
class Plan:
    """A planned path: the executed trajectory, the nominal it followed, per-obstacle clearances (m), how it ended.

    Parameters
    ----------
    trajectory: the closed loop (just the start state when the goal was rejected).
    nominal: the nominal rollout. labels, classes: each obstacle's label and resolved class.
    positions: (n, d) obstacle positions, m. clearances: (n,) m, the path's closest approach to each.
    goal: (d,) m, the scene's goal.
    outcome: ``arrived``, ``settled`` (at rest short of the goal), ``timeout`` (``max_time`` ran
        out) or ``rejected`` (not planned: see ``reason``).
    reason: why it did not arrive ("" when it did).
    claims: the obstacles whose keep-out or reach holds the goal (:mod:`wary.controller.obstacles.claims`).
    max_time: s, the longest the loop was allowed to run.
    """

    trajectory: Trajectory
    nominal: Rollout
    labels: tuple[str, ...]
    classes: tuple[str, ...]
    positions: np.ndarray
    clearances: np.ndarray
    goal: np.ndarray
    outcome: str
    reason: str = ""
    claims: tuple[GoalClaim, ...] = ()
    max_time: float = 0.0

    @property
    def arrived(self) -> bool:
        return self.outcome == ARRIVED

    @property
    def goal_error(self) -> float:
        """m from the last position to the scene's goal."""
        return float(np.linalg.norm(self.trajectory.p[-1] - self.goal))

    @property
    def arrival_time(self) -> float | None:
        """s from the start to the first moment at the goal and at rest, or None."""
        return float(self.trajectory.t[-1]) if self.arrived else None

    @property
    def duration(self) -> float:
        """s, the nominal motion's duration."""
        return float(self.nominal.t[-1])


def scene_obstacles(scene: Scene) -> list[SceneObstacle]:
    """The scene's obstacles as the controller sees them (label, position, optional size and orientation)."""
    return [SceneObstacle(o.class_name, np.array(o.position, float),
                          None if o.size is None else np.array(o.size, float),
                          o.quaternion if o.oriented else None) for o in scene.obstacles]


def _mm(p: np.ndarray) -> str:
    return "(" + ", ".join(f"{1000 * v:.1f}" for v in p) + ") mm"


def workspace_problem(limits: Limits, goal: np.ndarray) -> str:
    """Why the goal (d,) m cannot be reached because of the workspace box ("" if it can)."""
    if limits.contains(goal):
        return ""
    return (f"the goal {_mm(goal)} is outside the model's workspace "
            f"[{_mm(limits.lower)}, {_mm(limits.upper)}]")


def _ending(traj: Trajectory, goal: np.ndarray, max_time: float) -> str:
    err = 1000 * float(np.linalg.norm(traj.p[-1] - goal))
    t = float(traj.t[-1])
    if traj.outcome == SETTLED:
        return f"settled {err:.1f} mm from the goal at t = {t:.2f} s (at rest after the nominal motion)"
    if traj.outcome == TIMEOUT:
        speed = 1000 * float(np.linalg.norm(traj.X[-1, goal.shape[0]:]))
        return f"did not arrive within {max_time:.2f} s: {err:.1f} mm from the goal, moving at {speed:.1f} mm/s"
    return ""


def plan(model: Model, scene: Scene, catalogue: ClassCatalogue, *, scene_file: str | Path | None = None,
         max_time: float | None = None, fade_time: float = FADE_TIME, settle: float = SETTLED_TIME) -> Plan:
    """Plan ``scene`` with ``model``; obstacle classes come from ``catalogue``.

    ``max_time`` (s, > 0): the longest the closed loop runs, default :data:`MAX_TIME_FACTOR` times the
    nominal duration (shorter than the nominal, the plan cannot arrive: ``timeout``).
    ``fade_time`` (s): the arrival fade; 0 runs the loop without it, for comparisons only (the
    model was learned with :data:`~wary.controller.problem.arrival.FADE_TIME`).
    ``settle`` (s): at rest this long short of the goal after the nominal ends the loop as
    ``settled`` (``inf``: run on until ``max_time``).
    """
    if scene.dim != model.dim:
        raise InputError(f"scene is {scene.dim}-D but the model is {model.dim}-D", file=scene_file, field="start")
    if max_time is not None and not (np.isfinite(max_time) and max_time > 0):
        raise InputError(f"expected a positive number of seconds, got {max_time}", field="--max-time")
    s = model.settings
    duration = scene.duration or model.duration
    dt = s.dt
    n_nominal = round(duration / dt)
    start, goal = np.array(scene.start, float), np.array(scene.goal, float)
    nominal = model.skill.rollout(start, goal, n_nominal * dt, dt)
    limit = MAX_TIME_FACTOR * n_nominal * dt if max_time is None else float(max_time)
    n_steps = max(1, round(limit / dt))
    obstacles = scene_obstacles(scene)
    horizon = HorizonObstacles(obstacles, catalogue, model.dim, s.horizon)
    horizon.orient(nominal.x)
    s0 = np.concatenate([start, np.zeros(model.dim)])
    weights = s.weights(model.q)
    positions = np.array([o.position for o in obstacles], float).reshape(-1, model.dim)
    labels = tuple(o.label for o in obstacles)
    classes = tuple(e.name for e in horizon.entries)
    claims = tuple(goal_claims(horizon, goal, weights.Q))
    why = workspace_problem(s.limits, goal) or refusal(list(claims))
    if why:
        still = Trajectory(np.zeros(1), s0[None, :], np.zeros((0, model.dim)), np.zeros(0, np.int64), None, REJECTED)
        clear = np.linalg.norm(positions - start, axis=1)
        return Plan(still, nominal, labels, classes, positions, clear, goal, REJECTED, f"goal rejected: {why}",
                    claims, n_steps * dt)
    fade = obstacle_fade(nominal.x.shape[0], dt, fade_time)
    until = ArrivalTest(goal, after=n_nominal * dt, settle=settle, rest_after=(fade.shape[0] - 1) * dt)
    static = all(f == "centre" for f in horizon.feature) and not np.any(horizon.kind == KIND_QUADRATIC)
    if static:
        traj = run_static(s0, nominal.x, nominal.v, n_steps, horizon=s.horizon, dt=dt, weights=weights,
                          limits=s.limits, kind=horizon.set_kind, weight=horizon.weight, precision=horizon.precision,
                          margin=horizon.margin, positions=horizon.centre_anchors(), max_iter=s.max_iter, tol=s.tol,
                          fade=fade, until=until)
    else:
        controller = RecedingHorizon(ILQRSolver(s.horizon, dt, s.max_iter, s.tol), weights, s.limits)
        first, _ = reference_window(nominal.x, nominal.v, 0, s.horizon)
        traj = run(s0, nominal.x, nominal.v, n_steps, controller, horizon.obstacles_at(first), fade=fade, until=until)
    clear = np.array([np.min(np.linalg.norm(traj.p - p, axis=1)) for p in positions])
    return Plan(traj, nominal, labels, classes, positions, clear, goal, traj.outcome,
                _ending(traj, goal, n_steps * dt), claims, n_steps * dt)


def catalogue_for(model_dir: str | Path) -> ClassCatalogue:
    """The class catalogue a model plans with: built-ins, plugins, then the model's classes."""
    return load_catalogue(model_dir)
