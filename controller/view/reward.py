"""The learned reward field around the current obstacles, for ``/wary/reward`` (numpy; no I/O).

The field is the one ``wary plot`` draws (:func:`wary.controller.planning.field.reward_field`):
``R(x) = -(x - x_n)^T Q (x - x_n) - sum_o w_c exp(-f_o^T R_c^-1 f_o)``, with ``x_n`` the foot of
the perpendicular on the motion's nominal path and ``f_o = x - O`` (a class with a standoff is
centred behind its object; surface and radial features are drawn from the object's centre).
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
from wary.controller.obstacles.terms import HorizonObstacles, SceneObstacle
from wary.controller.planning.field import reward_field
from wary.controller.problem.reward import nearest_on_path

GRID_PAD = 0.03  # m around the nominal and the obstacles
GRID_MIN_CELL = 0.002  # m
GRID_MAX_CELLS = 80  # along the longer side (80 x 60 cells of two float32: 38 kB a field)
CLOUD_SPACING = 0.004  # m
CLOUD_MAX_HALF = 0.06  # m: the largest half side of an obstacle's lattice
CLOUD_FLOOR = 0.05  # of the largest |weight|: fainter points are left out
NOMINAL_POINTS = 120  # the nominal is resampled to at most this many vertices for the field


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
    reward = reward_field(xs, ys, path, np.asarray(Q, float), terms)
    obstacle = reward_field(xs, ys, path, np.zeros((2, 2)), terms)
    z = float(np.mean(nominal[:, 2]))
    return RewardGrid(np.array([lo[0], lo[1], z]), cell, reward.astype(np.float32), obstacle.astype(np.float32))


def reward_cloud(nominal: np.ndarray, labels: Sequence[str], positions: np.ndarray, catalogue, Q: np.ndarray
                 ) -> RewardCloud:
    """The field of a 3-D model near each obstacle: ``nominal`` (K+1, 3), ``positions`` (n, 3) m, ``Q`` (3, 3)."""
    nominal = _resampled(np.asarray(nominal, float).reshape(-1, 3))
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
    obstacle = np.zeros(len(pts))
    for w, P, centre in terms:
        f = pts - centre
        obstacle -= w * np.exp(-np.einsum("nd,de,ne->n", f, P, f))
    floor = CLOUD_FLOOR * max(abs(w) for w, _, _ in terms)
    keep = np.abs(obstacle) >= floor
    pts, obstacle = pts[keep], obstacle[keep]
    e = pts - nearest_on_path(pts, nominal) if len(pts) else np.zeros((0, 3))
    reward = obstacle - np.einsum("nd,de,ne->n", e, np.asarray(Q, float), e)
    return RewardCloud(pts, reward.astype(np.float32), obstacle.astype(np.float32))
