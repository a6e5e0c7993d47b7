"""The closed-loop controller on the model dynamics: what ``wary plan`` runs and IOC fits.

At each step k the MPC plans over the reference window k..k+H, the first action is applied to the
double integrator, and the plan is shifted to warm-start the next step. With static point
features the whole loop is compiled (:func:`run_static`), and can also propagate the
sensitivities of the executed trajectory to the reward parameters for inverse optimal control.

Both loops weight the obstacle terms by the arrival fade of the nominal
(:func:`wary.controller.problem.arrival.obstacle_fade`, unless given another), so that the goal is
the loop's equilibrium once the nominal has ended; given an :class:`~wary.controller.problem.arrival.ArrivalTest`
they stop as soon as the tool is at the goal and at rest, or has settled elsewhere.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit
from wary.controller.base.kernel_arrays import kernel_array
from wary.controller.mpc.ilqr import ilqr_solve
from wary.controller.mpc.receding import RecedingHorizon, reference_window
from wary.controller.mpc.sensitivity import plan_sensitivity
from wary.controller.problem.arrival import ArrivalTest, fade_window, obstacle_fade
from wary.controller.problem.limits import Limits
from wary.controller.problem.obstacle_set import ObstacleSet
from wary.controller.problem.weights import Weights


@dataclass(frozen=True)
class Trajectory:
    """An executed closed-loop trajectory.

    Parameters
    ----------
    t: (N+1,) s. X: (N+1, 2d) states [p, v]. U: (N, d) applied accelerations, m/s^2.
    iterations: (N,) solver iterations per step.
    S: (N+1, 2d, P) sensitivities dX/dtheta, or None.
    outcome: with an arrival test, how the loop ended: ``arrived`` (at the goal, at rest; the last
        state is the first such), ``settled`` (at rest short of it), ``timeout`` (neither within
        the steps allowed); ``""`` without one.
    """

    t: np.ndarray
    X: np.ndarray
    U: np.ndarray
    iterations: np.ndarray
    S: np.ndarray | None = None
    outcome: str = ""

    @property
    def p(self) -> np.ndarray:
        d = self.U.shape[1]
        return self.X[:, :d]


OUTCOMES = ("timeout", "arrived", "settled")  # Trajectory.outcome by the compiled loop's code


@njit(cache=True, nogil=True)
def _arrival(X, k, d, goal, tol, speed, after, rest_after, rest_steps, rest):
    """Outcome code after state X[k] (0 going on, 1 arrived, 2 settled short) and the updated rest count.

    Arrival counts from step ``after``, rest (towards settling) from step ``rest_after``.
    """
    if tol < 0.0 or k < after:
        return 0, 0
    e = 0.0
    v = 0.0
    for i in range(d):
        e += (X[k, i] - goal[i]) ** 2
        v += X[k, d + i] ** 2
    if v > speed * speed:
        return 0, 0
    if e <= tol * tol:
        return 1, rest
    if k < rest_after:
        return 0, 0
    rest += 1
    return (2 if rest >= rest_steps else 0), rest


# nogil: IOC runs one closed loop per demonstration on several threads at once.
@njit(cache=True, nogil=True)
def _run_static(s0, ref_p, ref_v, ref_fade, n_steps, H, dt, acc, vel, lower, upper, Q, Qv, Ra, kind,
                weight, prec_track, margin, positions, max_iter, tol, want_sens, dQ, dW, dP_track,
                goal, stop_tol, stop_speed, stop_after, rest_after, rest_steps, X_out, U_out, S_out, iters_out):
    # positions (T, n, d), prec_track (T, n, d, d), dP_track (T, n, d, d, P): the obstacles at each step
    # (T = 1: static); step k sees entry min(k, T - 1) over its whole horizon, as the controller holds
    # the latest detection over its horizon
    d = ref_p.shape[1]
    n = 2 * d
    n_ref = ref_p.shape[0]
    n_obs = kind.shape[0]
    n_par = dQ.shape[2]
    n_track = positions.shape[0]
    anchors = np.empty((H + 1, n_obs, d))
    qg = np.zeros((H + 1, n_obs, d))
    qH = np.zeros((H + 1, n_obs, d, d))
    rp = np.empty((H + 1, d))
    rv = np.empty((H + 1, d))
    fw = np.empty(H + 1)
    Uw = np.zeros((H, d))
    X = np.zeros((H + 1, n))
    U = np.zeros((H, d))
    K = np.zeros((H, d, n))
    kff = np.zeros((H, d))
    K0 = np.zeros((d, n))
    k0 = np.zeros((d, n_par))
    X_out[0] = s0
    S_out[0] = 0.0
    rest = 0
    for k in range(n_steps):
        at = min(k, n_track - 1)
        prec = prec_track[at]
        dP = dP_track[at]
        if k == 0 or at == k:
            for h in range(H + 1):
                for o in range(n_obs):
                    for i in range(d):
                        anchors[h, o, i] = positions[at, o, i]
        for h in range(H + 1):
            j = min(k + h, n_ref - 1)
            fw[h] = ref_fade[min(k + h, ref_fade.shape[0] - 1)]
            for i in range(d):
                rp[h, i] = ref_p[j, i]
                rv[h, i] = ref_v[j, i] if k + h < n_ref - 1 else 0.0
        _, it = ilqr_solve(X_out[k], Uw, dt, acc, vel, lower, upper, rp, rv, Q, Qv, Ra, kind,
                           weight, prec, margin, anchors, qg, qH, fw, max_iter, tol, X, U, K, kff)
        iters_out[k] = it
        U_out[k] = U[0]
        X_out[k + 1] = X[1]
        if want_sens:
            plan_sensitivity(X, U, dt, acc, vel, lower, upper, rp, Q, Qv, Ra, kind, weight, prec,
                             margin, anchors, fw, dQ, dW, dP, K0, k0)
            # s_{k+1} = A s_k + B u_0(s_k, theta)
            for p in range(n_par):
                for i in range(d):
                    du = k0[i, p]
                    for c in range(n):
                        du += K0[i, c] * S_out[k, c, p]
                    S_out[k + 1, i, p] = S_out[k, i, p] + dt * S_out[k, d + i, p] + 0.5 * dt * dt * du
                    S_out[k + 1, d + i, p] = S_out[k, d + i, p] + dt * du
        for h in range(H - 1):
            Uw[h] = U[h + 1]
        Uw[H - 1] = U[H - 1]
        code, rest = _arrival(X_out, k + 1, d, goal, stop_tol, stop_speed, stop_after, rest_after, rest_steps, rest)
        if code > 0:
            return k + 1, code
    return n_steps, 0


def _fade(ref_p: np.ndarray, dt: float, fade: np.ndarray | None) -> np.ndarray:
    if fade is None:
        return obstacle_fade(ref_p.shape[0], dt)
    fade = kernel_array(np.reshape(fade, -1))
    if fade.shape[0] < 1:
        raise ValueError("fade: expected at least one value")
    return fade


def _arrival_args(until: ArrivalTest | None, d: int, dt: float) -> tuple:
    """(goal, tolerance, speed, first step, first rest step, rest steps) for the compiled test; tolerance -1: none."""
    if until is None:
        return np.zeros(d), -1.0, 0.0, 0, 0, 1
    after = int(np.ceil(until.after / dt - 1e-9))
    rest_after = after if until.rest_after is None else int(np.ceil(until.rest_after / dt - 1e-9))
    return (np.asarray(until.goal, float).reshape(d), float(until.tolerance), float(until.speed), after,
            rest_after, max(1, round(min(until.settle, 1e9) / dt)))


def run_static(
    s0: np.ndarray,
    ref_p: np.ndarray,
    ref_v: np.ndarray,
    n_steps: int,
    *,
    horizon: int,
    dt: float,
    weights: Weights,
    limits: Limits,
    kind: np.ndarray,
    weight: np.ndarray,
    precision: np.ndarray,
    margin: np.ndarray,
    positions: np.ndarray,
    max_iter: int = 10,
    tol: float = 1e-6,
    param_derivs: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    fade: np.ndarray | None = None,
    until: ArrivalTest | None = None,
) -> Trajectory:
    """Run the compiled closed loop for ``n_steps`` against static point-feature obstacles.

    Parameters
    ----------
    s0: (2d,) initial state. ref_p, ref_v: (K+1, d) nominal rollout sampled at ``dt``.
    kind, weight, margin: (n,) obstacle terms; precision: (n, d, d); positions: (n, d), m.
        Moving obstacles (a demonstration's recorded motion): positions (T, n, d) and precision
        (T, n, d, d) (or (n, d, d)) per step; step k plans with entry min(k, T-1) over its whole
        horizon, as the controller holds the latest detection.
    param_derivs: optional (dQ (d, d, P), dW (n, P), dP (n, d, d, P) or per step (T, n, d, d, P));
        when given, the trajectory carries ``S`` = dX/dtheta (N+1, 2d, P).
    fade: (F,) weight of the obstacle terms at each step from the nominal's start (past its last
        value, the last value holds); default the arrival fade
        :func:`~wary.controller.problem.arrival.obstacle_fade` (1 along the nominal, to 0 after it).
    until: stop at arrival or settling (the trajectory is then shorter than ``n_steps``).
    """
    d = limits.dim
    n_obs = len(kind)
    if param_derivs is None:
        dQ, dW, dP = np.zeros((d, d, 0)), np.zeros((n_obs, 0)), np.zeros((n_obs, d, d, 0))
    else:
        dQ, dW, dP = (kernel_array(a) for a in param_derivs)
    n_par = dQ.shape[2]
    X = np.zeros((n_steps + 1, 2 * d))
    U = np.zeros((n_steps, d))
    S = np.zeros((n_steps + 1, 2 * d, n_par))
    iters = np.zeros(n_steps, np.int64)
    ref_p = kernel_array(ref_p)
    track = np.asarray(positions, float)
    track = track.reshape(n_obs, d)[None] if track.ndim < 3 else track
    prec = np.asarray(precision, float)
    prec = prec.reshape(n_obs, d, d)[None] if prec.ndim < 4 else prec
    dP = dP[None] if dP.ndim == 4 else dP
    if track.shape[1:] != (n_obs, d) or prec.shape[1:] != (n_obs, d, d) or dP.shape[1:] != (n_obs, d, d, n_par):
        raise ValueError(f"positions, precision, dP: expected (T,) + {(n_obs, d)}, {(n_obs, d, d)}, "
                         f"{(n_obs, d, d, n_par)}, got {track.shape}, {prec.shape}, {dP.shape}")
    steps = {track.shape[0], prec.shape[0], dP.shape[0]} - {1}
    if len(steps) > 1:
        raise ValueError(f"positions, precision, dP: expected one number of steps (or 1), got {sorted(steps)}")
    T = steps.pop() if steps else 1
    track, prec, dP = (kernel_array(np.broadcast_to(a, (T, *a.shape[1:]))) for a in (track, prec, dP))
    done, code = _run_static(
        kernel_array(s0), ref_p, kernel_array(ref_v), _fade(ref_p, float(dt), fade),
        int(n_steps), int(horizon), float(dt), limits.acc, limits.vel, limits.lower, limits.upper,
        weights.Q, weights.Qv, weights.Ra, kernel_array(kind, np.int64), kernel_array(weight),
        prec, kernel_array(margin), track, int(max_iter), float(tol),
        param_derivs is not None, dQ, dW, dP, *_arrival_args(until, d, float(dt)), X, U, S, iters,
    )
    n = done + 1
    return Trajectory(np.arange(n) * dt, X[:n], U[:done], iters[:done], S[:n] if param_derivs is not None else None,
                      "" if until is None else OUTCOMES[code])


def run(
    s0: np.ndarray,
    ref_p: np.ndarray,
    ref_v: np.ndarray,
    n_steps: int,
    controller: RecedingHorizon,
    obstacles_at: Callable[[int, np.ndarray | None], ObstacleSet],
    *,
    fade: np.ndarray | None = None,
    until: ArrivalTest | None = None,
) -> Trajectory:
    """Run any solver in closed loop; ``obstacles_at(k, previous_plan_X)`` gives each step's terms.

    This is the general path (shaped obstacles linearised once per step, moving obstacles, the
    L-BFGS reference); for static point features it matches :func:`run_static` step for step,
    ``fade`` and ``until`` included.
    """
    H = controller.solver.horizon
    d = controller.limits.dim
    dt = controller.solver.dt
    X = np.zeros((n_steps + 1, 2 * d))
    U = np.zeros((n_steps, d))
    iters = np.zeros(n_steps, np.int64)
    X[0] = s0
    ref_fade = _fade(np.asarray(ref_p, float), float(dt), fade)
    goal, stop_tol, stop_speed, stop_after, rest_after, rest_steps = _arrival_args(until, d, float(dt))
    controller.reset()
    plan = None
    done, code, rest = n_steps, 0, 0
    for k in range(n_steps):
        rp, rv = reference_window(ref_p, ref_v, k, H)
        sol = controller.step(X[k], rp, rv, obstacles_at(k, plan).faded(fade_window(ref_fade, k, H)))
        plan = sol.X
        U[k] = sol.U[0]
        X[k + 1] = sol.X[1]
        iters[k] = sol.iterations
        code, rest = _arrival(X, k + 1, d, goal, stop_tol, stop_speed, stop_after, rest_after, rest_steps, rest)
        if code > 0:
            done = k + 1
            break
    n = done + 1
    return Trajectory(np.arange(n) * dt, X[:n], U[:done], iters[:done], None,
                      "" if until is None else OUTCOMES[code])
