"""The ``surface`` and ``radial`` features' anchors of primitives over a horizon, in one compiled pass.

A shape-aware term is linearised every control step at the previous plan's positions: per obstacle,
the nearest surface point of its geometry to each of the H+1 predicted tool positions, turned into
the feature's anchor. :mod:`.features` does that with numpy, one obstacle at a time (and it is the
reference the tests hold this module to); with 16 primitives beside the path that is a few hundred
small numpy calls per tick, about 3 ms of a 2 ms period. :func:`primitive_anchors` computes the same
anchors for every primitive obstacle (sphere, box, cylinder, capsule, each in its own axes) and every
step in one numba call, without the GIL. Meshes stay with :mod:`.features` (FCL queries).

The same definitions as :mod:`.features`: outside, the nearest surface point ``s``; inside, its mirror
``2 x - s``; ``radial``: ``x - |phi| unit(x - c)``; ``surface`` with a path direction: the tie-break
of :func:`wary.controller.geometry.features.tiebreak_anchors` (:data:`~.features.TIE_WIDTH`,
:data:`~.features.HEAD_ON_ANGLE`).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from wary.controller.geometry.clearance import CAPSULE, CYLINDER, SPHERE
from wary.controller.geometry.features import HEAD_ON_ANGLE, TIE_WIDTH

SURFACE, RADIAL = 0, 1
FEATURE_CODES = {"surface": SURFACE, "radial": RADIAL}
_COS0 = float(np.cos(HEAD_ON_ANGLE))


@njit(cache=True, nogil=True, inline="always")
def _nearest_local(kind, dims, q, s):
    """Nearest surface point ``s`` (3,) of a primitive at the origin to ``q`` (3,), in place; the signed distance."""
    if kind == SPHERE:
        n = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2])
        if n > 1e-15:
            for i in range(3):
                s[i] = dims[0] * q[i] / n
        else:
            s[0], s[1], s[2] = dims[0], 0.0, 0.0
        return n - dims[0]
    if kind == CAPSULE:
        z = min(max(q[2], -dims[1]), dims[1])
        vx, vy, vz = q[0], q[1], q[2] - z
        n = np.sqrt(vx * vx + vy * vy + vz * vz)
        if n > 1e-15:
            s[0], s[1], s[2] = dims[0] * vx / n, dims[0] * vy / n, z + dims[0] * vz / n
        else:
            s[0], s[1], s[2] = dims[0], 0.0, z
        return n - dims[0]
    if kind == CYLINDER:  # the rectangle [0, r] x [-h, h] in (rho, z), swept about the axis
        rho = np.sqrt(q[0] * q[0] + q[1] * q[1])
        ux, uy = (q[0] / rho, q[1] / rho) if rho > 1e-15 else (1.0, 0.0)
        r, h, z = dims[0], dims[1], q[2]
        if rho > r or abs(z) > h:
            rn, zn = min(rho, r), min(max(z, -h), h)
            phi = np.sqrt((rho - rn) ** 2 + (z - zn) ** 2)
        elif r - rho <= h - abs(z):  # inside: the nearest face has the least slack (ties: the side)
            rn, zn, phi = r, z, -(r - rho)
        else:
            rn, zn, phi = rho, (h if z >= 0.0 else -h), -(h - abs(z))
        s[0], s[1], s[2] = ux * rn, uy * rn, zn
        return phi
    # box (half extents)
    outside = False
    for i in range(3):
        if abs(q[i]) > dims[i]:
            outside = True
    if outside:
        d2 = 0.0
        for i in range(3):
            s[i] = min(max(q[i], -dims[i]), dims[i])
            d2 += (q[i] - s[i]) ** 2
        return np.sqrt(d2)
    axis, slack = 0, dims[0] - abs(q[0])
    for i in range(1, 3):
        si = dims[i] - abs(q[i])
        if si < slack:
            axis, slack = i, si
    for i in range(3):
        s[i] = q[i]
    s[axis] = dims[axis] if q[axis] >= 0.0 else -dims[axis]
    return -slack


@njit(cache=True, nogil=True)
def primitive_anchors(P, rows, kinds, dims, centres, rotations, features, along, side, out):
    """The anchors of the obstacles ``rows`` at tool positions P (m, 3), m, written into ``out[:, rows]``.

    Parameters
    ----------
    P: (m, 3) tool positions, m. rows: (k,) the obstacles to do. kinds: (n,) shape codes
    (:mod:`.clearance`: sphere, box, cylinder, capsule). dims: (n, 3) m as ``Shape.dims``. centres: (n, 3) m.
    rotations: (n, 3, 3), each object's axes as columns (the identity when axis-aligned). features: (n,)
    :data:`SURFACE` or :data:`RADIAL`. along, side: (n, 3) the nominal's direction past each object and
    the way round (zeros: no tie-break). out: (m, n, 3) m.
    """
    m = P.shape[0]
    x = np.empty(3)
    q = np.empty(3)
    s_loc = np.empty(3)
    s = np.empty(3)
    for r in range(rows.shape[0]):
        o = rows[r]
        R = rotations[o]
        tie = along[o, 0] != 0.0 or along[o, 1] != 0.0 or along[o, 2] != 0.0
        for k in range(m):
            for i in range(3):
                x[i] = P[k, i]
            for j in range(3):  # q = R^T (x - c)
                q[j] = R[0, j] * (x[0] - centres[o, 0]) + R[1, j] * (x[1] - centres[o, 1]) \
                    + R[2, j] * (x[2] - centres[o, 2])
            phi = _nearest_local(kinds[o], dims[o], q, s_loc)
            for i in range(3):  # s = R s_loc + c
                s[i] = centres[o, i] + R[i, 0] * s_loc[0] + R[i, 1] * s_loc[1] + R[i, 2] * s_loc[2]
            if features[o] == RADIAL:
                vx, vy, vz = x[0] - centres[o, 0], x[1] - centres[o, 1], x[2] - centres[o, 2]
                n = np.sqrt(vx * vx + vy * vy + vz * vz)
                ux, uy, uz = (vx / n, vy / n, vz / n) if n > 1e-12 else (1.0, 0.0, 0.0)
                a = abs(phi)
                out[k, o, 0], out[k, o, 1], out[k, o, 2] = x[0] - a * ux, x[1] - a * uy, x[2] - a * uz
                continue
            fx, fy, fz = x[0] - s[0], x[1] - s[1], x[2] - s[2]
            dist = np.sqrt(fx * fx + fy * fy + fz * fz)
            if not tie or phi <= 0.0 or dist <= 1e-12:
                for i in range(3):
                    out[k, o, i] = 2.0 * x[i] - s[i] if phi < 0.0 else s[i]
                continue
            nx, ny, nz = fx / dist, fy / dist, fz / dist
            head_on = (-(nx * along[o, 0] + ny * along[o, 1] + nz * along[o, 2]) - _COS0) / (1.0 - _COS0)
            head_on = min(max(head_on, 0.0), 1.0)
            vx, vy, vz = x[0] - centres[o, 0], x[1] - centres[o, 1], x[2] - centres[o, 2]
            va = vx * along[o, 0] + vy * along[o, 1] + vz * along[o, 2]
            lx = vx - va * along[o, 0] + TIE_WIDTH * side[o, 0]
            ly = vy - va * along[o, 1] + TIE_WIDTH * side[o, 1]
            lz = vz - va * along[o, 2] + TIE_WIDTH * side[o, 2]
            ln = np.sqrt(lx * lx + ly * ly + lz * lz)
            if ln > 1e-12:
                lx, ly, lz = lx / ln, ly / ln, lz / ln
            else:
                lx = ly = lz = 0.0
            ux, uy, uz = nx + head_on * lx, ny + head_on * ly, nz + head_on * lz
            un = max(np.sqrt(ux * ux + uy * uy + uz * uz), 1e-300)
            out[k, o, 0] = x[0] - phi * ux / un
            out[k, o, 1] = x[1] - phi * uy / un
            out[k, o, 2] = x[2] - phi * uz / un
