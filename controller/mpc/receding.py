"""Receding-horizon control: reference windows, warm starts and one solve per tick."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from wary.controller.mpc.solution import Solution, Solver
from wary.controller.problem.limits import Limits
from wary.controller.problem.obstacle_set import ObstacleSet
from wary.controller.problem.weights import Weights


def reference_window(ref_p: np.ndarray, ref_v: np.ndarray, k: int, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """Nominal positions and velocities for horizon steps k..k+H (H+1, d), held at the end.

    The reference is indexed by time (the DMP rollout sampled at the MPC step), not by the foot of
    the perpendicular: progress along the path is never lost when the tool is pushed aside.
    Past the end of the nominal rollout it stays at the goal with zero velocity.

    Parameters
    ----------
    ref_p, ref_v: (K+1, d) nominal positions (m) and velocities (m/s) at t = j dt.
    k: current step index (>= 0). horizon: H.
    """
    n = ref_p.shape[0]
    idx = np.minimum(np.arange(k, k + horizon + 1), n - 1)
    v = ref_v[idx].copy()
    v[np.arange(k, k + horizon + 1) >= n - 1] = 0.0
    return ref_p[idx], v


def shift_warm_start(U: np.ndarray) -> np.ndarray:
    """The previous plan advanced by one step, its last action repeated: (H, d) -> (H, d)."""
    out = np.empty_like(U)
    out[:-1] = U[1:]
    out[-1] = U[-1]
    return out


@dataclass
class RecedingHorizon:
    """Holds the warm start between ticks and solves one MPC per tick.

    Parameters
    ----------
    solver: any :class:`Solver` (default iLQR or the L-BFGS reference).
    weights, limits: the problem's cost weights and hard limits.
    """

    solver: Solver
    weights: Weights
    limits: Limits
    _U: np.ndarray | None = field(default=None, init=False, repr=False)

    def reset(self) -> None:
        """Forget the warm start (new goal, new skill)."""
        self._U = None

    def step(self, s: np.ndarray, ref_p: np.ndarray, ref_v: np.ndarray, obstacles: ObstacleSet) -> Solution:
        """Plan from state ``s`` (2d,) against the window ``ref_p``, ``ref_v`` (H+1, d).

        The action to apply is ``solution.U[0]``; it already respects every hard limit.
        """
        H = self.solver.horizon
        d = self.limits.dim
        U0 = np.zeros((H, d)) if self._U is None else shift_warm_start(self._U)
        sol = self.solver.solve(s, U0, ref_p, ref_v, self.weights, self.limits, obstacles)
        self._U = sol.U
        return sol
