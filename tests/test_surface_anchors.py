"""The compiled anchors of primitives (geometry/surface_anchors.py) against the numpy ones (geometry/features.py)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from wary.controller.geometry.clearance import KIND_CODES
from wary.controller.geometry.features import anchors_from_nearest, radial_anchors, tiebreak_anchors, way_round
from wary.controller.geometry.shapes import Shape, nearest_on_shape
from wary.controller.geometry.surface_anchors import FEATURE_CODES, primitive_anchors

from tests.support.shape_strategies import primitive_shapes


def oriented_shapes():
    return primitive_shapes(coord=st.floats(-0.05, 0.05, allow_nan=False), size=st.floats(0.002, 0.03), oriented=True)


def reference(shape: Shape, P: np.ndarray, feature: str, along: np.ndarray, side: np.ndarray) -> np.ndarray:
    s, phi = nearest_on_shape(shape, P)
    if feature == "radial":
        return radial_anchors(P, phi, shape.centre)
    if along.any():
        return tiebreak_anchors(P, s, phi, shape.centre, along, side)
    return anchors_from_nearest(P, s, phi)


@settings(max_examples=150, deadline=None)
@given(shapes=st.lists(oriented_shapes(), min_size=1, max_size=4), seed=st.integers(0, 2**31),
       feature=st.sampled_from(["surface", "radial"]), tie=st.booleans())
def test_compiled_anchors_are_the_numpy_features(shapes, seed, feature, tie):
    rng = np.random.default_rng(seed)
    n = len(shapes)
    # tool positions around the objects: outside, on and inside them, and at their centres
    P = np.vstack([shapes[0].centre + rng.normal(scale=0.02, size=(28, 3)), [s.centre for s in shapes[:3]]])
    along = np.zeros((n, 3))
    side = np.zeros((n, 3))
    if tie:
        for o, sh in enumerate(shapes):
            a = rng.normal(size=3)
            along[o] = a / np.linalg.norm(a)
            across = np.cross(along[o], [0.0, 0.0, 1.0])
            side[o] = way_round(sh, along[o], across / np.linalg.norm(across))
    out = np.full((P.shape[0], n, 3), np.nan)
    rows = np.arange(n, dtype=np.int64)
    primitive_anchors(P, rows, np.array([KIND_CODES[s.kind] for s in shapes], np.int64),
                      np.array([s.dims for s in shapes], float), np.array([s.centre for s in shapes], float),
                      np.array([np.eye(3) if s.rotation is None else s.rotation for s in shapes], float),
                      np.full(n, FEATURE_CODES[feature], np.int64), along, side, out)
    for o, sh in enumerate(shapes):
        np.testing.assert_allclose(out[:, o], reference(sh, P, feature, along[o], side[o]), atol=1e-12)


def test_only_the_rows_asked_for_are_written():
    shapes = [Shape("sphere", [0.0, 0.0, -0.1], [0.01, 0, 0]), Shape("box", [0.05, 0.0, -0.1], [0.01, 0.01, 0.01])]
    out = np.full((3, 2, 3), 7.0)
    P = np.array([[0.0, 0.03, -0.1], [0.05, 0.03, -0.1], [0.02, 0.0, -0.1]])
    primitive_anchors(P, np.array([1], np.int64), np.array([0, 1], np.int64), np.array([s.dims for s in shapes]),
                      np.array([s.centre for s in shapes]), np.tile(np.eye(3), (2, 1, 1)), np.zeros(2, np.int64),
                      np.zeros((2, 3)), np.zeros((2, 3)), out)
    assert np.all(out[:, 0] == 7.0)
    np.testing.assert_allclose(out[1, 1], [0.05, 0.01, -0.1])  # the box's side face, nearest the tool
