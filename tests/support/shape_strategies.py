"""Hypothesis strategies for primitive obstacle shapes (tests/test_collision.py, tests/test_surface_anchors.py)."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation
from wary.controller.geometry.shapes import Shape

COORD = st.floats(-0.08, 0.08, allow_nan=False)  # m
SIZE = st.floats(0.003, 0.03)  # m
HEIGHT = st.floats(-0.15, -0.05)  # m, below the remote centre of motion


@st.composite
def primitive_shapes(draw, coord=COORD, size=SIZE, height=HEIGHT, oriented: bool = False):
    """A sphere, box, cylinder or capsule: centre (``coord``, ``coord``, ``height``) m, dimensions ``size`` m;
    with ``oriented``, turned by a random rotation half of the time."""
    kind = draw(st.sampled_from(["sphere", "box", "cylinder", "capsule"]))
    centre = np.array([draw(coord), draw(coord), draw(height)])
    dims = np.array([draw(size), draw(size), draw(size)])
    if kind == "sphere":
        dims[1:] = 0
    elif kind != "box":
        dims[2] = 0
    R = None
    if oriented and draw(st.booleans()):
        R = Rotation.from_rotvec(np.array([draw(coord), draw(coord), draw(coord)]) * 30).as_matrix()
    return Shape(kind, centre, dims, rotation=R)
