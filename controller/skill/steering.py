"""The hand-tuned baseline: a skill model with Hoffmann et al.'s (2009) steering-angle coupling.

Per obstacle ``o`` the acceleration ``p = (gamma / tau) R v phi exp(-beta phi)`` is added to the
transformation system, where ``phi`` is the angle between the velocity ``v`` and the direction
``o - x`` and ``R`` turns ``v`` by 90 degrees about ``r = (o - x) x v`` (in 2-D: towards the side
away from the obstacle). Dividing gamma by the motion duration ``tau`` is Hoffmann's time scaling
(his ``tau v' = ... + p(x, tau x')``), so one (gamma, beta) works for any duration. The term
ignores the distance to the obstacle: it steers as soon as the motion heads roughly towards it.

``grid_tune`` picks (gamma, beta) per obstacle class by exhaustive search on training
demonstrations, minimising the RMS distance between rollout and demonstration after arc-length
resampling; all candidates of one demonstration are integrated together as one batch.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import product

import numpy as np
from wary.controller.base.checks import check_array
from wary.controller.base.errors import ArrayCheckError
from wary.controller.skill.base import Rollout, SkillModel, check_endpoints, output_steps
from wary.controller.skill.integrate import integrate_rk4
from wary.controller.skill.metrics import arc_length_resample

# RK4 steps per rollout, at least; more when the coupling could turn the velocity by more than
# MAX_TURN_PER_STEP radians in one step (it acts like a rotation, which RK4 only resolves finely)
MIN_RK4_STEPS = 1000
MAX_TURN_PER_STEP = 0.2

DEFAULT_GAMMAS = (0.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0)
DEFAULT_BETAS = (1.0, 2.0, 20.0 / math.pi, 10.0)


@dataclass(frozen=True)
class SteeringParams:
    """Steering-angle coupling gain ``gamma`` (dimensionless) and angular decay ``beta`` (1/rad)."""

    gamma: float
    beta: float


def steering_acceleration(
    x: np.ndarray,
    v: np.ndarray,
    obstacles: np.ndarray,
    gamma: np.ndarray,
    beta: np.ndarray,
    tau: float,
) -> np.ndarray:
    """Sum of the steering-angle accelerations of all obstacles.

    Parameters
    ----------
    x, v: (B, d) positions (m) and velocities (m/s).  obstacles: (m, d) positions, m.
    gamma, beta: (B, m) per-candidate, per-obstacle parameters.  tau: motion duration, s.

    Returns (B, d), m/s^2.
    """
    rel = obstacles[None, :, :] - x[:, None, :]
    vv = v[:, None, :]
    speed = np.linalg.norm(v, axis=1)[:, None]
    dist = np.linalg.norm(rel, axis=2)
    cos = np.einsum("bmd,bmd->bm", rel, np.broadcast_to(vv, rel.shape))
    cos = cos / np.maximum(dist * speed, 1e-300)
    phi = np.arccos(np.clip(cos, -1.0, 1.0))
    if x.shape[1] == 2:
        side = np.sign(rel[..., 0] * vv[..., 1] - rel[..., 1] * vv[..., 0])
        turned = side[..., None] * np.stack([-vv[..., 1], vv[..., 0]], axis=-1)
    else:
        r = np.cross(rel, np.broadcast_to(vv, rel.shape))
        rn = np.linalg.norm(r, axis=2, keepdims=True)
        # r is orthogonal to v, so rotating v by 90 degrees about r is r_hat x v
        r_hat = np.where(rn > 0.0, r / np.maximum(rn, 1e-300), 0.0)
        turned = np.cross(r_hat, np.broadcast_to(vv, rel.shape))
    mag = gamma / tau * phi * np.exp(-beta * phi)
    return np.einsum("bm,bmd->bd", mag, turned)


def _batch_rollout(
    model: SkillModel,
    start: np.ndarray,
    goal: np.ndarray,
    duration: float,
    dt: float,
    obstacles: np.ndarray,
    gamma: np.ndarray,
    beta: np.ndarray,
    v0: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll out B coupled candidates; returns t (K+1,), x and v (K+1, B, d)."""
    k_out, total = output_steps(duration, dt)
    # per unit of normalised time the turn rate is at most gamma * max_phi(phi exp(-beta phi))
    # summed over obstacles
    phi_star = np.minimum(1.0 / np.maximum(beta, 1e-12), np.pi)
    turn = float(np.max(np.sum(np.abs(gamma) * phi_star * np.exp(-beta * phi_star), axis=1)))
    steps = max(MIN_RK4_STEPS, math.ceil(turn / MAX_TURN_PER_STEP)) if gamma.size else 0
    sub = max(1, math.ceil(max(steps, MIN_RK4_STEPS) / k_out))
    h = dt / sub
    n = k_out * sub
    u = model.attractor(start, goal, total, np.arange(2 * n + 1) * (0.5 * h))
    k, c = model.gains(total)
    b = gamma.shape[0]
    x0 = np.repeat(start[None, :], b, axis=0)
    vel0 = np.zeros_like(x0) if v0 is None else np.repeat(v0[None, :], b, axis=0)
    if obstacles.shape[0] == 0:
        coupling = None
    else:
        def coupling(xx, vv):
            return steering_acceleration(xx, vv, obstacles, gamma, beta, total)
    xs, vs = integrate_rk4(x0, vel0, u, k, c, h, coupling)
    return np.arange(k_out + 1) * dt, xs[::sub], vs[::sub]


def rollout_steering(
    model: SkillModel,
    start: np.ndarray,
    goal: np.ndarray,
    duration: float,
    dt: float,
    obstacles: np.ndarray,
    gamma: float | Sequence[float] | np.ndarray,
    beta: float | Sequence[float] | np.ndarray,
    *,
    v0: np.ndarray | None = None,
) -> Rollout:
    """Roll out ``model`` with the steering-angle coupling of every obstacle.

    Parameters
    ----------
    model: a DMP or DS-GMR.  start, goal: (d,) m.  duration: s.  dt: output spacing, s.
    obstacles: (m, d) point obstacles, m.  gamma, beta: scalars or (m,) per obstacle.
    v0: (d,) initial velocity, m/s (default at rest).
    """
    start, goal = check_endpoints(model, start, goal)
    obs = check_array("obstacles", obstacles, (None, model.dim))
    m = obs.shape[0]
    g = np.broadcast_to(check_array("gamma", gamma), (m,))[None, :]
    bt = np.broadcast_to(check_array("beta", beta), (m,))[None, :]
    if np.any(g < 0.0) or np.any(bt < 0.0):
        raise ArrayCheckError("gamma, beta: expected non-negative values")
    vel0 = None if v0 is None else check_array("v0", v0, (model.dim,))
    t, xs, vs = _batch_rollout(model, start, goal, duration, dt, obs, g, bt, vel0)
    return Rollout(t=t, x=xs[:, 0].copy(), v=vs[:, 0].copy())


SteeringDemo = tuple[np.ndarray, np.ndarray, np.ndarray]


def _check_tuning_inputs(
    model: SkillModel, demos: Sequence[SteeringDemo], classes: Sequence[str | Sequence[str]]
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]]:
    if len(demos) != len(classes):
        raise ArrayCheckError(f"classes: expected {len(demos)} entries, got {len(classes)}")
    out = []
    for i, (item, cls) in enumerate(zip(demos, classes, strict=True)):
        if len(item) != 3:
            raise ArrayCheckError(f"demos[{i}]: expected a (t, x, obstacles) triple")
        t = check_array(f"demos[{i}].t", item[0], (None,))
        x = check_array(f"demos[{i}].x", item[1], (t.shape[0], model.dim))
        obs = check_array(f"demos[{i}].obstacles", item[2], (None, model.dim))
        if t.shape[0] < 2 or t[-1] <= t[0]:
            raise ArrayCheckError(f"demos[{i}].t: expected >= 2 samples spanning a positive time")
        names = [cls] * obs.shape[0] if isinstance(cls, str) else [str(c) for c in cls]
        if len(names) != obs.shape[0]:
            raise ArrayCheckError(
                f"classes[{i}]: expected {obs.shape[0]} class names, got {len(names)}"
            )
        out.append((t, x, obs, names))
    return out


def _demo_errors(
    model: SkillModel,
    demo: tuple[np.ndarray, np.ndarray, np.ndarray, list[str]],
    gamma: np.ndarray,
    beta: np.ndarray,
    n_resample: int,
    n_steps: int,
) -> np.ndarray:
    """Arc-length RMS error (B,) of B candidate parameter sets on one demonstration."""
    t, x, obs, _ = demo
    duration = float(t[-1] - t[0])
    _, xs, _ = _batch_rollout(model, x[0], x[-1], duration, duration / n_steps, obs, gamma, beta)
    ref = arc_length_resample(x, n_resample)
    errs = np.empty(gamma.shape[0])
    for b in range(gamma.shape[0]):
        diff = arc_length_resample(xs[:, b], n_resample) - ref
        errs[b] = math.sqrt(float(np.mean(np.sum(diff * diff, axis=1))))
    return errs


def _param_arrays(
    names: list[str], params: dict[str, SteeringParams]
) -> tuple[np.ndarray, np.ndarray]:
    """(1, m) gamma and beta rows for obstacles of the given classes (m may be 0)."""
    g = np.array([params[c].gamma for c in names], dtype=float)
    b = np.array([params[c].beta for c in names], dtype=float)
    return g.reshape(1, len(names)), b.reshape(1, len(names))


def steering_loss(
    model: SkillModel,
    demos: Sequence[SteeringDemo],
    classes: Sequence[str | Sequence[str]],
    params: dict[str, SteeringParams],
    *,
    n_resample: int = 100,
    n_steps: int = 250,
) -> float:
    """Mean over demonstrations of the arc-length RMS distance (m) between rollout and demo.

    Parameters
    ----------
    model: the nominal skill.  demos: (t (n,) s, x (n, d) m, obstacles (m, d) m) triples; each
    is rolled out from its start to its end in its duration.  classes: per demo, one class name
    for all its obstacles or one per obstacle.  params: class name -> SteeringParams.
    n_resample: arc-length samples for the distance.  n_steps: output steps per rollout.
    """
    checked = _check_tuning_inputs(model, demos, classes)
    missing = sorted({c for d in checked for c in d[3]} - params.keys())
    if missing:
        raise ArrayCheckError(f"params: no parameters for class(es) {missing}")
    errs = []
    for demo in checked:
        g, b = _param_arrays(demo[3], params)
        errs.append(_demo_errors(model, demo, g, b, n_resample, n_steps)[0])
    return float(np.mean(errs))


def grid_tune(
    model: SkillModel,
    demos: Sequence[SteeringDemo],
    classes: Sequence[str | Sequence[str]],
    *,
    gammas: Sequence[float] = DEFAULT_GAMMAS,
    betas: Sequence[float] = DEFAULT_BETAS,
    n_resample: int = 100,
    n_steps: int = 250,
    rounds: int = 5,
) -> dict[str, SteeringParams]:
    """Grid-tune (gamma, beta) per obstacle class on training demonstrations.

    Parameters
    ----------
    model: the nominal skill.  demos, classes: as for ``steering_loss``.
    gammas, betas: the grid.  n_resample, n_steps: as for ``steering_loss``.
    rounds: at most this many coordinate-descent rounds over the classes (each class is tuned
        with the others held at their current values); they stop when a round changes nothing.
        Only demonstrations that mix classes need more than one.

    Returns class name -> SteeringParams. Without mixed scenes each class gets the grid point of
    least mean error over the demonstrations that contain it (ties: first in grid order,
    gamma-major); with mixed scenes the result is a coordinate-wise optimum of the total error,
    not necessarily the joint one.
    """
    checked = _check_tuning_inputs(model, demos, classes)
    if len(gammas) == 0 or len(betas) == 0:
        raise ArrayCheckError("gammas, betas: expected non-empty grids")
    if min(gammas) < 0.0 or min(betas) < 0.0:
        raise ArrayCheckError("gammas, betas: expected non-negative values")
    order: list[str] = []
    for d in checked:
        order.extend(c for c in d[3] if c not in order)
    grid = list(product(gammas, betas))
    params = {c: SteeringParams(float(grid[0][0]), float(grid[0][1])) for c in order}
    index = dict.fromkeys(order, 0)
    mixed = any(len(set(d[3])) > 1 for d in checked)
    for _ in range(rounds if mixed else 1):
        changed = False
        for cls in order:
            total = np.zeros(len(grid))
            for demo in checked:
                names = demo[3]
                if cls not in names:
                    continue
                g0, b0 = _param_arrays(names, params)
                g = np.repeat(g0, len(grid), axis=0)
                b = np.repeat(b0, len(grid), axis=0)
                mine = np.array([c == cls for c in names])
                g[:, mine] = np.array([p[0] for p in grid])[:, None]
                b[:, mine] = np.array([p[1] for p in grid])[:, None]
                total += _demo_errors(model, demo, g, b, n_resample, n_steps)
            best = int(np.argmin(total))
            # keep the incumbent on a tie, so that rounds cannot cycle between equal points
            if total[best] < total[index[cls]]:
                index[cls] = best
                params[cls] = SteeringParams(float(grid[best][0]), float(grid[best][1]))
                changed = True
        if not changed:
            break
    return params
