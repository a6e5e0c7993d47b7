"""The learned reward field around the current obstacles, for ``/wary/reward`` (numpy; no I/O).

The field is the one ``wary plot`` draws (:func:`wary.controller.planning.field.reward_field`):
``R(x) = -(x - x_n)^T Q (x - x_n) - sum_o w_c exp(-f_o^T R_c^-1 f_o)``, with ``x_n`` the foot of
the perpendicular on the motion's nominal path and ``f_o = x - O`` (a class with a standoff is
centred behind its object; surface and radial features are drawn from the object's centre). Here
``x_n`` is the nearest point of the nominal resampled every :data:`PATH_SPACING` (a KD tree: a
field costs a few milliseconds instead of the exact feet's tens), within half that spacing of
the exact foot along the path (``tests/test_view_parts.py`` compares the two).
Path-frame classes are oriented along the nominal, so the field needs one: there is none before
the first ``controller/nominal``.

* A planar model: :func:`reward_grid`, a grid in the task plane (the nominal's height in
  ``PSM1_base``: a planar task's frame is a translation of the base frame, so the field is
  computed in base x, y directly) around the nominal and the obstacles.
* A 3-D model: :func:`reward_cloud`, points of a lattice around each obstacle where its term
  matters (at least :data:`CLOUD_FLOOR` of the largest class weight), each with the reward there.

Both carry ``reward`` (the whole field) and ``obstacle_reward`` (the obstacle terms alone, whose
scale is not swamped by the quadratic far field).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree
from wary.controller.obstacles.terms import HorizonObstacles, SceneObstacle

GRID_PAD = 0.03  # m around the nominal and the obstacles
GRID_MIN_CELL = 0.002  # m
GRID_MAX_CELLS = 80  # along the longer side (80 x 60 cells of two float32: 38 kB a field)
CLOUD_SPACING = 0.004  # m
CLOUD_MAX_HALF = 0.06  # m: the largest half side of an obstacle's lattice
CLOUD_FLOOR = 0.05  # of the largest |weight|: fainter points are left out
NOMINAL_POINTS = 120  # the nominal is resampled to at most this many vertices for the path frames
PATH_SPACING = 5e-4  # m between the samples of the nominal that x_n is taken from


@dataclass(frozen=True)
class RewardGrid:
    """The field on a grid in a horizontal plane of ``PSM1_base``.

    ``origin`` (3,) m: the corner of cell (0, 0); ``cell`` m; ``reward`` and ``obstacle_reward``
    (rows, columns) with rows along +y and columns along +x, the value at each cell's centre.
    """

    origin: np.ndarray
    cell: float
    reward: np.ndarray
    obstacle_reward: np.ndarray


@dataclass(frozen=True)
class RewardCloud:
    """The field at ``points`` (n, 3) m of ``PSM1_base``: ``reward`` and ``obstacle_reward`` (n,)."""

    points: np.ndarray
    reward: np.ndarray
    obstacle_reward: np.ndarray


def field_terms(labels: Sequence[str], positions: np.ndarray, catalogue, nominal: np.ndarray):
    """(weight, world precision (d, d), centre (d,)) of each obstacle's term and its reach (n,) m.

    ``labels`` (n), ``positions`` (n, d) m and ``nominal`` (K+1, d) m in the same coordinates.
    """
    d = nominal.shape[1]
    obs = [SceneObstacle(lab, np.asarray(p, float)) for lab, p in zip(labels, positions, strict=True)]
    horizon = HorizonObstacles(obs, catalogue, d, 1)
    horizon.orient(nominal)
    anchors = horizon.centre_anchors()
    terms = [(float(w), P, a if f in ("centre", "push") else o.position) for w, P, o, a, f in
             zip(horizon.weight, horizon.precision, horizon.obstacles, anchors, horizon.feature, strict=True)]
    return terms, np.asarray(horizon.reach, float)


def nearest_on_nominal(points: np.ndarray, nominal: np.ndarray, spacing: float = PATH_SPACING) -> np.ndarray:
    """The nearest point (m, d) of the polyline ``nominal`` (K+1, d) to each of ``points`` (m, d), m,
    found among its samples every ``spacing`` m of arc length."""
    seg = np.linalg.norm(np.diff(nominal, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    keep = np.concatenate([[True], seg > 0])  # np.interp wants increasing arc lengths
    s, vertices = s[keep], nominal[keep]
    if len(s) < 2:
        return np.broadcast_to(vertices[0], points.shape).copy()
    t = np.linspace(0.0, s[-1], max(2, int(np.ceil(s[-1] / spacing)) + 1))
    dense = np.column_stack([np.interp(t, s, vertices[:, k]) for k in range(nominal.shape[1])])
    return dense[cKDTree(dense).query(points)[1]]


def field_at(points: np.ndarray, nominal: np.ndarray, Q: np.ndarray, terms) -> tuple[np.ndarray, np.ndarray]:
    """``reward`` and ``obstacle_reward`` (m,) at ``points`` (m, d) m: the nominal (K+1, d) m, ``Q`` (d, d),
    ``terms`` of :func:`field_terms`."""
    obstacle = np.zeros(len(points))
    for w, P, centre in terms:
        f = points - centre
        obstacle -= w * np.exp(-np.einsum("nd,de,ne->n", f, P, f))
    e = points - nearest_on_nominal(points, nominal) if len(points) else np.zeros_like(points)
    return obstacle - np.einsum("nd,de,ne->n", e, np.asarray(Q, float), e), obstacle


def _resampled(nominal: np.ndarray) -> np.ndarray:
    n = nominal.shape[0]
    if n <= NOMINAL_POINTS:
        return nominal
    return nominal[np.unique(np.linspace(0, n - 1, NOMINAL_POINTS).round().astype(int))]


def reward_grid(nominal: np.ndarray, labels: Sequence[str], positions: np.ndarray, catalogue, Q: np.ndarray
                ) -> RewardGrid:
    """The field of a planar model around ``nominal`` (K+1, 3) and the obstacles ``positions`` (n, 3), m.

    ``labels`` (n) the obstacles' labels; ``Q`` (2, 2) the tracking weight, 1/m^2.
    """
    nominal = np.asarray(nominal, float).reshape(-1, 3)
    positions = np.asarray(positions, float).reshape(-1, 3)
    path = _resampled(nominal[:, :2])
    xy = np.concatenate([path, positions[:, :2]])
    lo, hi = xy.min(axis=0) - GRID_PAD, xy.max(axis=0) + GRID_PAD
    cell = max(GRID_MIN_CELL, float(np.max(hi - lo)) / GRID_MAX_CELLS)
    nx, ny = (int(np.ceil(v)) for v in (hi - lo) / cell)
    xs = lo[0] + (np.arange(nx) + 0.5) * cell
    ys = lo[1] + (np.arange(ny) + 0.5) * cell
    terms, _ = field_terms(labels, positions[:, :2], catalogue, path)
    X, Y = np.meshgrid(xs, ys)
    reward, obstacle = field_at(np.column_stack([X.ravel(), Y.ravel()]), nominal[:, :2], Q, terms)
    z = float(np.mean(nominal[:, 2]))
    return RewardGrid(np.array([lo[0], lo[1], z]), cell, reward.reshape(X.shape).astype(np.float32),
                      obstacle.reshape(X.shape).astype(np.float32))


def reward_cloud(nominal: np.ndarray, labels: Sequence[str], positions: np.ndarray, catalogue, Q: np.ndarray
                 ) -> RewardCloud:
    """The field of a 3-D model near each obstacle: ``nominal`` (K+1, 3), ``positions`` (n, 3) m, ``Q`` (3, 3)."""
    full = np.asarray(nominal, float).reshape(-1, 3)
    nominal = _resampled(full)
    positions = np.asarray(positions, float).reshape(-1, 3)
    terms, reach = field_terms(labels, positions, catalogue, nominal)
    if not terms:
        return RewardCloud(np.zeros((0, 3)), np.zeros(0, np.float32), np.zeros(0, np.float32))
    blocks = []
    for (_, _, centre), r in zip(terms, reach, strict=True):
        half = min(float(r), CLOUD_MAX_HALF) if np.isfinite(r) else CLOUD_MAX_HALF
        ticks = np.arange(-half, half + 1e-12, CLOUD_SPACING)
        g = np.stack(np.meshgrid(ticks, ticks, ticks, indexing="ij"), axis=-1).reshape(-1, 3)
        blocks.append(g + centre)
    pts = np.unique(np.round(np.concatenate(blocks) / CLOUD_SPACING), axis=0) * CLOUD_SPACING
    reward, obstacle = field_at(pts, full, Q, terms)
    keep = np.abs(obstacle) >= CLOUD_FLOOR * max(abs(w) for w, _, _ in terms)
    return RewardCloud(pts[keep], reward[keep].astype(np.float32), obstacle[keep].astype(np.float32))
