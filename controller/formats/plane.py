"""Planar scenes in the arm's 3-D base frame: the 2-D point (x, y) is ``plane_origin + (x, y, 0)``.

A 2-D scene or demonstration lies in the plane through ``plane_origin`` spanned by the x and y
axes of ``PSM1_base`` (origin at the remote centre of motion; at zero joints the shaft points
along -z). Messages on the wire are always 3-D in ``PSM1_base``; the simulator places a 2-D
scene with :func:`to_base` and ``wary record --dims 2`` projects back with :func:`to_plane`.

Without a ``plane_origin`` the plane is :data:`DEFAULT_PLANE_ORIGIN`
(:mod:`wary.controller.formats.default_plane`: 15 cm below the RCM).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from wary.controller.base.errors import InputError
from wary.controller.formats.default_plane import DEFAULT_PLANE_ORIGIN
from wary.controller.formats.scene import Scene

__all__ = ["DEFAULT_PLANE_ORIGIN", "plane_origin_of", "to_base", "to_plane"]


def plane_origin_of(
    scene: Scene | None = None, override: Sequence[float] | None = None
) -> np.ndarray:
    """The plane's origin (3,) m: ``override``, else ``scene.plane_origin``, else the default."""
    if override is not None:
        origin = override
    elif scene is not None and scene.plane_origin is not None:
        origin = scene.plane_origin
    else:
        origin = DEFAULT_PLANE_ORIGIN
    arr = np.asarray(origin, dtype=float).reshape(-1)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise InputError(
            f"expected three finite coordinates, got {list(origin)}", field="plane_origin"
        )
    return arr


def to_base(points: np.ndarray, plane_origin: Sequence[float]) -> np.ndarray:
    """Points (n, 2) on the plane, or (n, 3) already 3-D, -> (n, 3) in the base frame (m)."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    if pts.shape[1] == 3:
        return pts.copy()
    if pts.shape[1] != 2:
        raise ValueError(f"points: expected 2 or 3 columns, got {pts.shape[1]}")
    return np.column_stack([pts, np.zeros(len(pts))]) + np.asarray(plane_origin, dtype=float)


def to_plane(points: np.ndarray, plane_origin: Sequence[float]) -> np.ndarray:
    """Points (n, 3) in the base frame -> (n, 2) plane coordinates (orthogonal projection, m)."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    if pts.shape[1] != 3:
        raise ValueError(f"points: expected 3 columns, got {pts.shape[1]}")
    return pts[:, :2] - np.asarray(plane_origin, dtype=float)[:2]
