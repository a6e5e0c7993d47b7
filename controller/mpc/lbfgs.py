"""The paper's MPC solver as a reference: L-BFGS over the action sequence (Schmidt's minConf in the
paper; scipy's L-BFGS-B here) with box bounds on the accelerations.

L-BFGS-B only knows bounds on its variables, so the velocity and workspace limits become quadratic
penalties on the open-loop rollout; the executed plan is then clamped by the same
:func:`~wary.controller.mpc.ilqr.action_bounds` as the default solver, so that both respect the
hard limits and the comparison is about optimisation quality and speed. Cost and gradient (by the
adjoint recursion) are compiled, so the comparison is not one of interpreters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.optimize import minimize
from wary.controller.base.kernel_arrays import kernel_array
from wary.controller.mpc.ilqr import STAGE_WORK, rollout, stage_cost
from wary.controller.mpc.solution import Solution
from wary.controller.problem.limits import Limits
from wary.controller.problem.obstacle_set import ObstacleSet
from wary.controller.problem.reward import PARTS_GRADIENT
from wary.controller.problem.weights import Weights


@njit(cache=True, nogil=True)
def penalised_cost_grad(Uflat, s0, dt, vel, lower, upper, rho, ref_p, ref_v, Q, Qv, Ra,
                        kind, weight, prec, margin, anchors, qg, qH, fade):
    """Open-loop cost of ``U`` plus ``rho`` times squared limit violations, and its exact gradient."""
    d = ref_p.shape[1]
    H = Uflat.shape[0] // d
    n = 2 * d
    U = Uflat.reshape((H, d))
    X = np.empty((H + 1, n))
    X[0] = s0
    lx = np.empty(n)
    wv = np.empty((3, d))
    wm = np.zeros((STAGE_WORK, d, d))
    J = 0.0
    for h in range(H):
        for i in range(d):
            X[h + 1, i] = X[h, i] + dt * X[h, d + i] + 0.5 * dt * dt * U[h, i]
            X[h + 1, d + i] = X[h, d + i] + dt * U[h, i]
            for j in range(d):
                J += U[h, i] * Ra[i, j] * U[h, j]
    grad = np.empty((H, d))
    lam = np.zeros(n)
    for h in range(H, 0, -1):
        # the gradient alone: L-BFGS never sees a Hessian
        J += stage_cost(X[h], h, ref_p, ref_v, Q, Qv, kind, weight, prec, margin, anchors, qg, qH, fade,
                        np.int64(PARTS_GRADIENT), lx, wm[0], wv, wm)
        for i in range(d):
            p = X[h, i]
            v = X[h, d + i]
            if v > vel[i]:
                J += rho * (v - vel[i]) ** 2
                lx[d + i] += 2.0 * rho * (v - vel[i])
            elif v < -vel[i]:
                J += rho * (v + vel[i]) ** 2
                lx[d + i] += 2.0 * rho * (v + vel[i])
            if p > upper[i]:
                J += rho * (p - upper[i]) ** 2
                lx[i] += 2.0 * rho * (p - upper[i])
            elif p < lower[i]:
                J += rho * (p - lower[i]) ** 2
                lx[i] += 2.0 * rho * (p - lower[i])
        # lam_h = lx_h + A^T lam_{h+1}
        for i in range(d):
            lam_p = lx[i] + lam[i]
            lam_v = lx[d + i] + dt * lam[i] + lam[d + i]
            lam[i] = lam_p
            lam[d + i] = lam_v
        for i in range(d):
            gi = 0.5 * dt * dt * lam[i] + dt * lam[d + i]
            for j in range(d):
                gi += 2.0 * Ra[i, j] * U[h - 1, j]
            grad[h - 1, i] = gi
    return J, grad.reshape(H * d)


@dataclass
class LBFGSSolver:
    """Reference solver: scipy L-BFGS-B with analytic gradient; limits other than acceleration as penalties.

    Parameters
    ----------
    horizon: H, steps. dt: s. max_iter: L-BFGS iteration cap. penalty: weight on squared violations.
    tol: scipy's ``ftol`` (relative decrease of the cost below which it stops). gtol: scipy's
    ``gtol`` (largest projected gradient component below which it stops). The defaults are tight
    (a reference near the optimum); ``bench/mpc.py`` also runs it at its loosest setting that still
    matches the default solver's closed-loop cost.
    """

    horizon: int = 30
    dt: float = 0.02
    max_iter: int = 200
    penalty: float = 1e6
    tol: float = 1e-10
    gtol: float = 1e-9

    def solve(
        self,
        s0: np.ndarray,
        U0: np.ndarray,
        ref_p: np.ndarray,
        ref_v: np.ndarray,
        weights: Weights,
        limits: Limits,
        obstacles: ObstacleSet,
    ) -> Solution:
        H = self.horizon
        d = limits.dim
        s0 = kernel_array(s0)
        ref_p = kernel_array(ref_p)
        ref_v = kernel_array(ref_v)
        args = (s0, self.dt, limits.vel, limits.lower, limits.upper, self.penalty, ref_p, ref_v,
                weights.Q, weights.Qv, weights.Ra, obstacles.kind, obstacles.weight,
                obstacles.precision, obstacles.margin, obstacles.anchors, obstacles.quad_g,
                obstacles.quad_H, obstacles.fade)
        bounds = [(-a, a) for _ in range(H) for a in limits.acc]
        x0 = np.clip(np.asarray(U0, float).reshape(-1), -np.tile(limits.acc, H), np.tile(limits.acc, H))
        res = minimize(penalised_cost_grad, x0, args=args, jac=True, method="L-BFGS-B", bounds=bounds,
                       options={"maxiter": self.max_iter, "ftol": self.tol, "gtol": self.gtol})
        # Execute through the same clamp as the default solver: hard limits hold for both.
        X = np.zeros((H + 1, 2 * d))
        U = np.zeros((H, d))
        work = np.zeros((5, d))
        cost = rollout(s0, np.zeros((H, d, 2 * d)), np.zeros((H, d)), X, res.x.reshape(H, d), 0.0,
                       self.dt, limits.acc, limits.vel, limits.lower, limits.upper, ref_p, ref_v,
                       weights.Q, weights.Qv, weights.Ra, obstacles.kind, obstacles.weight,
                       obstacles.precision, obstacles.margin, obstacles.anchors, obstacles.quad_g,
                       obstacles.quad_H, obstacles.fade, X, U, False, work, np.zeros((STAGE_WORK, d, d)))
        return Solution(X, U, float(cost), int(res.nit))
