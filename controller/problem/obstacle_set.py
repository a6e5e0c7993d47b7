"""Solver-ready obstacle terms for one solve: kinds, weights, precisions, margins, per-step anchors."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from wary.controller.base.checks import check_array
from wary.controller.base.kernel_arrays import kernel_array


@dataclass
class ObstacleSet:
    """Solver-ready obstacle terms for one solve (see :mod:`wary.controller.problem.reward`).

    Parameters
    ----------
    kind: (n,) int64 KIND_* codes.
    weight: (n,) term weights.
    precision: (n, d, d) Gaussian precisions P = R_c^-1, 1/m^2.
    margin: (n,) keep-out margins, m.
    anchors: (H+1, n, d) anchor point of each obstacle at each horizon step, m; the feature is
        ``x - anchor``.
    quad_g, quad_H: (H+1, n, d), (H+1, n, d, d) quadratic models for KIND_QUADRATIC terms.
    fade: (H+1,) the weight of every obstacle term at each horizon step, in [0, 1] (default all 1;
        the arrival fade of :mod:`wary.controller.problem.arrival`).
    """

    kind: np.ndarray
    weight: np.ndarray
    precision: np.ndarray
    margin: np.ndarray
    anchors: np.ndarray
    quad_g: np.ndarray = field(default=None)  # type: ignore[assignment]
    quad_H: np.ndarray = field(default=None)  # type: ignore[assignment]
    fade: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self):
        steps, n, d = self.anchors.shape
        if self.quad_g is None:
            self.quad_g = np.zeros((steps, n, d))
        if self.quad_H is None:
            self.quad_H = np.zeros((steps, n, d, d))
        if self.fade is None:
            self.fade = np.ones(steps)
        else:
            self.fade = check_array("fade", self.fade, (steps,))

    def faded(self, fade: np.ndarray) -> ObstacleSet:
        """The same terms weighted by ``fade`` (H+1,) at each horizon step (the arrays are shared, not copied)."""
        return replace(self, fade=fade)

    @property
    def count(self) -> int:
        return int(self.kind.shape[0])

    @classmethod
    def empty(cls, steps: int, dim: int) -> ObstacleSet:
        """No obstacles, for a horizon of ``steps`` = H+1 states."""
        return cls(
            np.zeros(0, np.int64), np.zeros(0), np.zeros((0, dim, dim)), np.zeros(0), np.zeros((steps, 0, dim))
        )

    @classmethod
    def static(cls, kind, weight, precision, margin, positions: np.ndarray, steps: int) -> ObstacleSet:
        """Point-feature obstacles whose anchors are their positions (n, d) at every step."""
        positions = np.asarray(positions, float)
        return cls(
            kernel_array(kind, np.int64),
            kernel_array(weight),
            kernel_array(precision),
            kernel_array(margin),
            kernel_array(np.broadcast_to(positions, (steps, *positions.shape))),
        )
