"""The closed-loop controller on the model dynamics: what ``wary plan`` runs and IOC fits.

At each step k the MPC plans over the reference window k..k+H, the first action is applied to the
double integrator, and the plan is shifted to warm-start the next step. With static point
features the whole loop is compiled (:func:`run_static`), and can also propagate the
sensitivities of the executed trajectory to the reward parameters for inverse optimal control.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit
from wary.controller.mpc.ilqr import ilqr_solve
from wary.controller.mpc.receding import RecedingHorizon, reference_window
from wary.controller.mpc.sensitivity import plan_sensitivity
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
    """

    t: np.ndarray
    X: np.ndarray
    U: np.ndarray
    iterations: np.ndarray
    S: np.ndarray | None = None

    @property
    def p(self) -> np.ndarray:
        d = self.U.shape[1]
        return self.X[:, :d]


# nogil: IOC runs one closed loop per demonstration on several threads at once.
@njit(cache=True, nogil=True)
def _run_static(s0, ref_p, ref_v, n_steps, H, dt, acc, vel, lower, upper, Q, Qv, Ra, kind,
                weight, prec, margin, positions, max_iter, tol, want_sens, dQ, dW, dP,
                X_out, U_out, S_out, iters_out):
    d = ref_p.shape[1]
    n = 2 * d
    n_ref = ref_p.shape[0]
    n_obs = kind.shape[0]
    n_par = dQ.shape[2]
    anchors = np.empty((H + 1, n_obs, d))
    for h in range(H + 1):
        for o in range(n_obs):
            for i in range(d):
                anchors[h, o, i] = positions[o, i]
    qg = np.zeros((H + 1, n_obs, d))
    qH = np.zeros((H + 1, n_obs, d, d))
    rp = np.empty((H + 1, d))
    rv = np.empty((H + 1, d))
    Uw = np.zeros((H, d))
    X = np.zeros((H + 1, n))
    U = np.zeros((H, d))
    K = np.zeros((H, d, n))
    kff = np.zeros((H, d))
    K0 = np.zeros((d, n))
    k0 = np.zeros((d, n_par))
    X_out[0] = s0
    S_out[0] = 0.0
    for k in range(n_steps):
        for h in range(H + 1):
            j = min(k + h, n_ref - 1)
            for i in range(d):
                rp[h, i] = ref_p[j, i]
                rv[h, i] = ref_v[j, i] if k + h < n_ref - 1 else 0.0
        _, it = ilqr_solve(X_out[k], Uw, dt, acc, vel, lower, upper, rp, rv, Q, Qv, Ra, kind,
                           weight, prec, margin, anchors, qg, qH, max_iter, tol, X, U, K, kff)
        iters_out[k] = it
        U_out[k] = U[0]
        X_out[k + 1] = X[1]
        if want_sens:
            plan_sensitivity(X, U, dt, acc, vel, lower, upper, rp, Q, Qv, Ra, kind, weight, prec,
                             margin, anchors, dQ, dW, dP, K0, k0)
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
) -> Trajectory:
    """Run the compiled closed loop for ``n_steps`` against static point-feature obstacles.

    Parameters
    ----------
    s0: (2d,) initial state. ref_p, ref_v: (K+1, d) nominal rollout sampled at ``dt``.
    kind, weight, margin: (n,) obstacle terms; precision: (n, d, d); positions: (n, d), m.
    param_derivs: optional (dQ (d, d, P), dW (n, P), dP (n, d, d, P)); when given, the
        trajectory carries ``S`` = dX/dtheta (N+1, 2d, P).
    """
    d = limits.dim
    n_obs = len(kind)
    if param_derivs is None:
        dQ, dW, dP = np.zeros((d, d, 0)), np.zeros((n_obs, 0)), np.zeros((n_obs, d, d, 0))
    else:
        dQ, dW, dP = (np.ascontiguousarray(a, float) for a in param_derivs)
    n_par = dQ.shape[2]
    X = np.zeros((n_steps + 1, 2 * d))
    U = np.zeros((n_steps, d))
    S = np.zeros((n_steps + 1, 2 * d, n_par))
    iters = np.zeros(n_steps, np.int64)
    _run_static(
        np.asarray(s0, float), np.ascontiguousarray(ref_p, float), np.ascontiguousarray(ref_v, float),
        int(n_steps), int(horizon), float(dt), limits.acc, limits.vel, limits.lower, limits.upper,
        weights.Q, weights.Qv, weights.Ra, np.asarray(kind, np.int64), np.asarray(weight, float),
        np.ascontiguousarray(precision, float).reshape(n_obs, d, d), np.asarray(margin, float),
        np.ascontiguousarray(positions, float).reshape(n_obs, d), int(max_iter), float(tol),
        param_derivs is not None, dQ, dW, dP, X, U, S, iters,
    )
    return Trajectory(np.arange(n_steps + 1) * dt, X, U, iters, S if param_derivs is not None else None)


def run(
    s0: np.ndarray,
    ref_p: np.ndarray,
    ref_v: np.ndarray,
    n_steps: int,
    controller: RecedingHorizon,
    obstacles_at: Callable[[int, np.ndarray | None], ObstacleSet],
) -> Trajectory:
    """Run any solver in closed loop; ``obstacles_at(k, previous_plan_X)`` gives each step's terms.

    This is the general path (shaped obstacles linearised once per step, moving obstacles, the
    L-BFGS reference); for static point features it matches :func:`run_static` step for step.
    """
    H = controller.solver.horizon
    d = controller.limits.dim
    dt = controller.solver.dt
    X = np.zeros((n_steps + 1, 2 * d))
    U = np.zeros((n_steps, d))
    iters = np.zeros(n_steps, np.int64)
    X[0] = s0
    controller.reset()
    plan = None
    for k in range(n_steps):
        rp, rv = reference_window(ref_p, ref_v, k, H)
        sol = controller.step(X[k], rp, rv, obstacles_at(k, plan))
        plan = sol.X
        U[k] = sol.U[0]
        X[k + 1] = sol.X[1]
        iters[k] = sol.iterations
    return Trajectory(np.arange(n_steps + 1) * dt, X, U, iters)
