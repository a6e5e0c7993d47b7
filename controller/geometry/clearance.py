"""Certified lower bounds on tool-to-obstacle distances, compiled with numba.

:class:`wary.controller.geometry.collision.CollisionWorld` ranks the (step, obstacle, part) pairs of a
planned horizon by these bounds and asks FCL for exact distances only in that order, stopping as
soon as no bound can beat the best exact answer. The tighter the bound, the fewer FCL calls, so
for primitives the bounds are (nearly) exact:

* the tip is a point: its distance to a sphere, box, cylinder or capsule is closed form;
* the shaft is a segment: the distance from ``a + t (b - a)`` to a convex set is convex in t, so a
  golden-section search brackets its minimum, and the function being Lipschitz (constant |b - a|)
  turns the bracket into a rigorous lower bound (``value - bracket * |b - a|``);
* a mesh gets the larger of its bounding-sphere and bounding-box distances (its hull is unknown here).

The same search run to a 1e-10 bracket (:func:`segment_distance`) is the shaft's exact distance to an
axis-aligned primitive, which the collision world uses instead of an FCL call (see its module doc).

Shape codes: 0 sphere (radius), 1 box (half extents), 2 cylinder (radius, half length along z),
3 capsule (radius, half length along z), 4 mesh (bounding box half extents and bounding radius).
"""

from __future__ import annotations

import numpy as np
from numba import njit

SPHERE, BOX, CYLINDER, CAPSULE, MESH = 0, 1, 2, 3, 4
KIND_CODES = {"sphere": SPHERE, "box": BOX, "cylinder": CYLINDER, "capsule": CAPSULE, "mesh": MESH}

_GOLDEN = 0.6180339887498949
_ITERATIONS = 24  # bracket 0.618^24 ~ 1e-5 of the segment: bound within ~2 um for a 0.2 m shaft
_EXACT_ITERATIONS = 48  # segment_distance: 0.618^48 ~ 1e-10 of the segment


@njit(cache=True, nogil=True)
def point_distance(kind, dims, half, radius, qx, qy, qz):
    """Unsigned distance (m; 0 inside) from a point q (relative to the centre) to a shape; a lower bound for meshes."""
    if kind == SPHERE:
        return max(np.sqrt(qx * qx + qy * qy + qz * qz) - dims[0], 0.0)
    if kind == CYLINDER:
        dr = max(np.sqrt(qx * qx + qy * qy) - dims[0], 0.0)
        dz = max(abs(qz) - dims[1], 0.0)
        return np.sqrt(dr * dr + dz * dz)
    if kind == CAPSULE:
        z = min(max(qz, -dims[1]), dims[1])
        return max(np.sqrt(qx * qx + qy * qy + (qz - z) ** 2) - dims[0], 0.0)
    dx = max(abs(qx) - half[0], 0.0)
    dy = max(abs(qy) - half[1], 0.0)
    dz = max(abs(qz) - half[2], 0.0)
    box = np.sqrt(dx * dx + dy * dy + dz * dz)
    if kind == BOX:
        return box
    return max(box, np.sqrt(qx * qx + qy * qy + qz * qz) - radius)


@njit(cache=True, nogil=True, inline="always")
def _golden_section(kind, dims, half, radius, a, b, iterations):
    """Golden-section search of the convex ``t -> distance(a + t (b - a))`` over [0, 1] for ``iterations``
    steps: (the smallest distance found, m, including both ends; the final bracket's width in t). (0, 0)
    as soon as a point of the segment touches the shape."""
    ex, ey, ez = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    lo, hi = 0.0, 1.0
    t1 = hi - _GOLDEN * (hi - lo)
    t2 = lo + _GOLDEN * (hi - lo)
    g1 = point_distance(kind, dims, half, radius, a[0] + t1 * ex, a[1] + t1 * ey, a[2] + t1 * ez)
    g2 = point_distance(kind, dims, half, radius, a[0] + t2 * ex, a[1] + t2 * ey, a[2] + t2 * ez)
    for _ in range(iterations):
        if g1 <= 0.0 or g2 <= 0.0:
            return 0.0, 0.0
        if g1 < g2:
            hi = t2
            t2, g2 = t1, g1
            t1 = hi - _GOLDEN * (hi - lo)
            g1 = point_distance(kind, dims, half, radius, a[0] + t1 * ex, a[1] + t1 * ey, a[2] + t1 * ez)
        else:
            lo = t1
            t1, g1 = t2, g2
            t2 = lo + _GOLDEN * (hi - lo)
            g2 = point_distance(kind, dims, half, radius, a[0] + t2 * ex, a[1] + t2 * ey, a[2] + t2 * ez)
    ga = point_distance(kind, dims, half, radius, a[0], a[1], a[2])
    gb = point_distance(kind, dims, half, radius, b[0], b[1], b[2])
    return min(min(g1, g2), min(ga, gb)), hi - lo


@njit(cache=True, nogil=True)
def segment_lower_bound(kind, dims, half, radius, a, b):
    """A lower bound (m) on the distance from the segment ab (relative to the centre) to a shape."""
    best, bracket = _golden_section(kind, dims, half, radius, a, b, _ITERATIONS)
    # The minimum lies in the final bracket; g is |b - a|-Lipschitz in t, so it is at least min(g) - bracket |b - a|.
    length = np.sqrt((b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2 + (b[2] - a[2]) ** 2)
    return max(best - bracket * length, 0.0)


@njit(cache=True, nogil=True)
def segment_distance(kind, dims, half, radius, a, b):
    """The distance (m; 0 when they meet) from the segment ab (relative to the centre) to a convex primitive.

    The search of :func:`segment_lower_bound` to a bracket of 0.618^48 of the segment: the smallest value
    found exceeds the minimum by at most bracket * |b - a| (~2e-11 m for a 0.2 m shaft). For a mesh it is a
    distance to its bounding volumes, not to the mesh.
    """
    return _golden_section(kind, dims, half, radius, a, b, _EXACT_ITERATIONS)[0]


@njit(cache=True, nogil=True)
def horizon_bounds(P, centres, kinds, dims, half, radius, margins, tip_radius, shaft_radius, use_shaft, out):
    """Lower bounds on clearance for every (part, step, obstacle) of a horizon.

    Parameters
    ----------
    P: (m, 3) tool positions, m. centres: (n, 3). kinds: (n,) shape codes. dims, half: (n, 3), m.
    radius: (n,) bounding radii, m. margins: (n,) safety margins, m. tip_radius, shaft_radius: m.
    use_shaft: bound the shaft (segment from the origin, the RCM, to the tip) too.
    out: (2, m, n) output, m; ``out[1]`` is left untouched without the shaft.
    """
    m = P.shape[0]
    n = centres.shape[0]
    a = np.empty(3)
    b = np.empty(3)
    for k in range(m):
        for o in range(n):
            for i in range(3):
                b[i] = P[k, i] - centres[o, i]
                a[i] = -centres[o, i]
            d = point_distance(kinds[o], dims[o], half[o], radius[o], b[0], b[1], b[2])
            out[0, k, o] = d - tip_radius - margins[o] - 1e-9
            if use_shaft:
                d = segment_lower_bound(kinds[o], dims[o], half[o], radius[o], a, b)
                out[1, k, o] = d - shaft_radius - margins[o] - 1e-9
