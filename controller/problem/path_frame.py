"""The path frame of an obstacle: axes along the nominal path and across it, toward the obstacle.

A class learned in world axes cannot say "swerve early and wide" in a way that survives a new
goal: the path's direction past the obstacle changes, and a world-frame covariance elongated
along the old direction pushes the tool to the wrong side. Expressing a class's covariance in the
frame of the nominal path where it passes the obstacle (first axis along the path, second across
it toward the obstacle, third completing a right-handed frame in 3-D) makes the learned shape
travel with the task. The world-frame precision is then ``P_w = E P_path E^T`` with ``E`` the
frame's axes as columns.

The first axis is the path's direction over a window of ``TANGENT_WINDOW`` of arc length either
side of the point of the path nearest to the obstacle (clipped at the path's ends), not the single
segment there: a rollout that settles onto its goal (a DMP overshoots by a fraction of a
millimetre and comes back) has tiny segments pointing anywhere near its end, and an obstacle
beyond the end of the path (a crumb pushed into the dust pan) would take its frame from them.
"""

from __future__ import annotations

import numpy as np
from wary.controller.base.checks import check_array

TANGENT_WINDOW = 0.005  # m of arc length either side of the nearest point


def path_frames(path: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Axes (n, d, d) of each obstacle's path frame (columns: along, across toward it[, third]).

    Parameters
    ----------
    path: (K+1, d) nominal positions, m. positions: (n, d) obstacle positions, m.
    """
    path = check_array("path", path, (None, None))
    d = path.shape[1]
    pos = check_array("positions", positions, (None, d))
    frames = np.empty((pos.shape[0], d, d))
    seg = np.diff(path, axis=0)
    keep = np.linalg.norm(seg, axis=1) > 1e-12
    if not np.any(keep):
        frames[:] = np.eye(d)
        return frames
    a, ab = path[:-1][keep], seg[keep]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(ab, axis=1))])  # arc length at each kept point
    pts = np.vstack([a, a[-1:] + ab[-1:]])

    def at(u: float) -> np.ndarray:
        return np.array([np.interp(u, arc, pts[:, k]) for k in range(d)])

    for o, p in enumerate(pos):
        s = np.clip(np.einsum("nd,nd->n", p - a, ab) / np.einsum("nd,nd->n", ab, ab), 0.0, 1.0)
        foot = a + s[:, None] * ab
        i = int(np.argmin(np.linalg.norm(foot - p, axis=1)))
        u = arc[i] + s[i] * (arc[i + 1] - arc[i])
        t = at(min(arc[-1], u + TANGENT_WINDOW)) - at(max(0.0, u - TANGENT_WINDOW))
        e1 = t / np.linalg.norm(t) if np.linalg.norm(t) > 1e-12 else ab[i] / np.linalg.norm(ab[i])
        r = p - foot[i]
        r = r - (r @ e1) * e1
        if np.linalg.norm(r) < 1e-9:
            # Obstacle on the path: take the left normal (2-D) or any perpendicular (3-D).
            r = np.array([-e1[1], e1[0]]) if d == 2 else np.cross(e1, np.eye(3)[int(np.argmin(np.abs(e1)))])
        e2 = r / np.linalg.norm(r)
        frames[o, :, 0] = e1
        frames[o, :, 1] = e2
        if d == 3:
            frames[o, :, 2] = np.cross(e1, e2)
    return frames


def to_world(precision: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """World-frame precision (d, d) from a path-frame one and the frame's axes (d, d)."""
    return frame @ precision @ frame.T
