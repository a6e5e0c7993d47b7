"""The default MPC solver: the compiled box-constrained iLQR behind the :class:`Solver` interface."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from wary.controller.base.kernel_arrays import kernel_array
from wary.controller.mpc.ilqr import ilqr_solve
from wary.controller.mpc.solution import Solution
from wary.controller.problem.limits import Limits
from wary.controller.problem.obstacle_set import ObstacleSet
from wary.controller.problem.weights import Weights


@dataclass
class ILQRSolver:
    """Box-constrained iLQR with a bounded iteration count.

    Parameters
    ----------
    horizon: H, steps. dt: step, s. max_iter: iteration cap per solve (keeps a tick in budget).
    tol: relative cost improvement below which the solve stops.
    """

    horizon: int = 30
    dt: float = 0.02
    max_iter: int = 10
    tol: float = 1e-6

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
        X = np.zeros((H + 1, 2 * d))
        U = np.zeros((H, d))
        K = np.zeros((H, d, 2 * d))
        kff = np.zeros((H, d))
        cost, iters = ilqr_solve(
            kernel_array(s0), kernel_array(U0), self.dt,
            limits.acc, limits.vel, limits.lower, limits.upper,
            kernel_array(ref_p), kernel_array(ref_v),
            weights.Q, weights.Qv, weights.Ra,
            obstacles.kind, obstacles.weight, obstacles.precision, obstacles.margin,
            obstacles.anchors, obstacles.quad_g, obstacles.quad_H, obstacles.fade,
            self.max_iter, self.tol, X, U, K, kff,
        )
        return Solution(X, U, float(cost), int(iters))
