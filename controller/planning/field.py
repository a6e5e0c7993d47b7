"""The learned reward field of a scene, as the paper's figures draw it (numpy; no plotting here).

The field is drawn with the paper's nominal point (the foot of the perpendicular on the nominal
path); the controller itself uses the time-indexed nominal point.
"""

from __future__ import annotations

import numpy as np
from wary.controller.obstacles.terms import HorizonObstacles
from wary.controller.planning.plan import catalogue_for, scene_obstacles
from wary.controller.problem.reward import nearest_on_path


def scene_terms(model, scene, model_dir, nominal):
    """(weight, world precision, position) of each scene obstacle's Gaussian term, for the field."""
    horizon = HorizonObstacles(scene_obstacles(scene), catalogue_for(model_dir), model.dim, model.settings.horizon)
    horizon.orient(nominal)
    anchors = horizon.centre_anchors()  # a class with a standoff is centred behind its object
    return [(w, P, a if f in ("centre", "push") else o.position) for w, P, o, a, f in
            zip(horizon.weight, horizon.precision, horizon.obstacles, anchors, horizon.feature, strict=True)]


def reward_field(xs: np.ndarray, ys: np.ndarray, nominal: np.ndarray, Q: np.ndarray, terms, z: float = 0.0):
    """Reward R on the grid xs (nx,) x ys (ny,), m, returned as (ny, nx).

    Parameters
    ----------
    nominal: (K+1, d) nominal path, m. Q: (d, d) tracking weight. terms: (weight, world precision
    (d, d), position (d,)) per obstacle. z: height of the slice for 3-D models, m.
    """
    d = nominal.shape[1]
    X, Y = np.meshgrid(xs, ys)
    pts = np.column_stack([X.ravel(), Y.ravel()] + ([np.full(X.size, z)] if d == 3 else []))
    e = pts - nearest_on_path(pts, nominal)
    R = -np.einsum("nd,de,ne->n", e, Q, e)
    for w, P, pos in terms:
        f = pts - pos
        R -= w * np.exp(-np.einsum("nd,de,ne->n", f, P, f))
    return R.reshape(X.shape)
