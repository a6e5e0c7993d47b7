"""The task frame: where a model's coordinates sit in the arm's base frame (``PSM1_base``).

A 3-D model works in ``PSM1_base`` itself. A planar (2-D) model works in the plane through
``plane_origin`` spanned by the base frame's x and y axes (:mod:`wary.controller.formats.plane`, the
convention the simulator and ``wary record`` use): the task point ``(x, y)`` is the base point
``plane_origin + (x, y, 0)``. Messages on the wire are always 3-D in ``PSM1_base``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from wary.controller.base.checks import check_dim


@dataclass(frozen=True)
class TaskFrame:
    """Maps base-frame points (3,) m to task coordinates (d,) m and back.

    Parameters
    ----------
    dim: the model's dimension, 2 or 3.
    plane_origin: (3,) m, the origin of a planar task in ``PSM1_base`` (ignored for 3-D).
    """

    dim: int
    plane_origin: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        check_dim("dim", self.dim)
        origin = np.asarray(self.plane_origin, float).reshape(3)
        object.__setattr__(self, "plane_origin", origin)

    def to_task(self, p: np.ndarray) -> np.ndarray:
        """Base point (3,) m -> task point (d,) m (orthogonal projection onto the plane for 2-D)."""
        p = np.asarray(p, float)
        if self.dim == 3:
            return p.copy()
        return p[:2] - self.plane_origin[:2]

    def to_base(self, x: np.ndarray, z: float | None = None) -> np.ndarray:
        """Task point (d,) m -> base point (3,) m; for 2-D, ``z`` (m) overrides the plane's height."""
        x = np.asarray(x, float)
        if self.dim == 3:
            return x.copy()
        return np.array([x[0] + self.plane_origin[0], x[1] + self.plane_origin[1],
                         self.plane_origin[2] if z is None else z])

    def points_to_base(self, X: np.ndarray, z: float | None = None) -> np.ndarray:
        """Task points (n, d) m -> base points (n, 3) m; for 2-D, ``z`` (m) overrides the plane's height."""
        X = np.asarray(X, float).reshape(-1, self.dim)
        if self.dim == 3:
            return X.copy()
        out = np.empty((X.shape[0], 3))
        out[:, :2] = X + self.plane_origin[:2]
        out[:, 2] = self.plane_origin[2] if z is None else z
        return out

    def off_plane(self, p: np.ndarray) -> float:
        """Distance (m) of a base point (3,) from the task plane (0 for a 3-D task)."""
        if self.dim == 3:
            return 0.0
        return abs(float(np.asarray(p, float)[2]) - float(self.plane_origin[2]))

    @property
    def plane_z(self) -> float:
        """Height of the task plane in the base frame, m."""
        return float(self.plane_origin[2])
