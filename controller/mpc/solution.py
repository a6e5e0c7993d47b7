"""The result of one MPC solve and the interface every solver implements."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from wary.controller.problem.limits import Limits
from wary.controller.problem.obstacle_set import ObstacleSet
from wary.controller.problem.weights import Weights


@dataclass(frozen=True)
class Solution:
    """An MPC plan: states X (H+1, 2d), actions U (H, d) in m/s^2, its cost and iteration count."""

    X: np.ndarray
    U: np.ndarray
    cost: float
    iterations: int


class Solver(Protocol):
    """A receding-horizon solver for the double-integrator problem of :mod:`wary.controller.problem`."""

    horizon: int
    dt: float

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
        """Plan from state ``s0`` (2d,) with warm start ``U0`` (H, d) toward the reference (H+1, d)."""
        ...
