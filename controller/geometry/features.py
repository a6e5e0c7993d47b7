"""Shape-aware obstacle features: the nearest point of each obstacle's geometry to each tool position.

Primitives are answered in closed form (:func:`.shapes.nearest_on_shape`, exact and
vectorised, in the object's own axes); meshes by FCL distance queries with nearest points, at most
``budget`` queries per obstacle per call. Horizon steps beyond a term's reach (where its value is
negligible) are given the nearest point of the bounding box instead of a query; when more steps
need an exact answer than the budget allows, the budget is spread evenly over them and the rest
take the tangent plane of the nearest queried step (exact on flat faces, first-order on curved ones).

The feature of a tool point x is ``f = x - anchor``. Outside the geometry the anchor is the nearest
surface point s (``f`` points away from the surface, ``|f|`` is the distance). Inside, the anchor is
the mirror image ``2 x - s``, so that ``f = s - x`` still points outward with ``|f|`` the depth: the
feature is continuous across the surface and its gradient always leads out of the object.
"""

from __future__ import annotations

import fcl
import numpy as np
from wary.controller.geometry.collision import fcl_geometry
from wary.controller.geometry.shapes import Shape, box_point_distance, nearest_on_shape


class NearestPoints:
    """Nearest points of obstacle geometries: closed form for primitives, FCL for meshes.

    Parameters
    ----------
    shapes: the obstacles' geometries (n), in the arm base frame (3-D; see :func:`.shapes.embed`).
    """

    def __init__(self, shapes: list[Shape]):
        self.shapes = list(shapes)
        self._mesh = {
            o: (fcl.CollisionObject(fcl_geometry(s), fcl.Transform()), s.face_normals)
            for o, s in enumerate(self.shapes)
            if s.kind == "mesh"
        }
        self._point = fcl.CollisionObject(fcl.Sphere(0.0), fcl.Transform())
        self._request = fcl.DistanceRequest(enable_nearest_points=True)
        self.fcl_calls = 0

    def exact(self, o: int, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest surface points (m, 3) and signed distances (m,) of obstacle o to points (m, 3), m.

        For a mesh this makes one FCL call per point; inside is judged by the nearest face's normal
        (a closed, consistently wound mesh is assumed).
        """
        shape = self.shapes[o]
        if shape.kind != "mesh":
            return nearest_on_shape(shape, points)
        q = shape.to_local(points)  # the mesh's FCL object sits at the identity in its own frame
        obj, normals = self._mesh[o]
        nearest = np.empty_like(q)
        signed = np.empty(q.shape[0])
        for i in range(q.shape[0]):
            self._point.setTranslation(q[i])
            result = fcl.DistanceResult()
            d = max(float(fcl.distance(obj, self._point, self._request, result)), 0.0)
            s = np.asarray(result.nearest_points[0], float)
            nearest[i] = s
            inside = result.b1 >= 0 and float((q[i] - s) @ normals[result.b1]) < 0.0
            signed[i] = -d if inside else d
        self.fcl_calls += q.shape[0]
        return shape.to_base(nearest), signed

    def horizon(
        self, o: int, points: np.ndarray, reach: float, budget: int
    ) -> tuple[np.ndarray, np.ndarray, int]:
        """Nearest points for a horizon of tool positions with a bounded number of FCL calls.

        Parameters
        ----------
        o: obstacle index. points: (m, 3) predicted tool positions, m.
        reach: distance (m) beyond which the term is negligible; np.inf to query every step.
        budget: the most FCL calls to make (meshes only; >= 1).

        Returns
        -------
        nearest (m, 3), signed (m,) as :meth:`exact`, and the number of FCL calls made.
        """
        shape = self.shapes[o]
        P = np.asarray(points, float)
        if shape.kind != "mesh":
            s, phi = self.exact(o, P)
            return s, phi, 0
        half = shape.local_half_extents  # the bounding box in the object's own axes
        q = shape.to_local(P)
        nearest = shape.to_base(np.clip(q, -half, half))
        signed = box_point_distance(half, q)
        active = np.flatnonzero(signed <= reach)
        if active.size == 0:
            return nearest, signed, 0
        budget = max(1, int(budget))
        if active.size <= budget:
            sampled = active
        else:
            sampled = active[np.unique(np.round(np.linspace(0, active.size - 1, budget)).astype(np.int64))]
        s_q, phi_q = self.exact(o, P[sampled])
        nearest[sampled] = s_q
        signed[sampled] = phi_q
        rest = np.setdiff1d(active, sampled, assume_unique=True)
        if rest.size:
            # Outward normal at each sampled point; the rest project onto the nearest sample's tangent plane.
            v = P[sampled] - s_q
            norm = np.linalg.norm(v, axis=1)
            normal = np.where(
                (norm > 1e-12)[:, None], v * (np.sign(phi_q) / np.maximum(norm, 1e-300))[:, None], 0.0
            )
            j = np.abs(rest[:, None] - sampled[None, :]).argmin(axis=1)
            n_j = normal[j]
            ok = np.linalg.norm(n_j, axis=1) > 0.5
            height = np.einsum("mi,mi->m", P[rest] - s_q[j], n_j)
            proj = P[rest] - height[:, None] * n_j
            nearest[rest] = np.where(ok[:, None], proj, s_q[j])
            signed[rest] = np.where(ok, height, np.linalg.norm(P[rest] - s_q[j], axis=1))
        return nearest, signed, int(sampled.size)


def anchors_from_nearest(points: np.ndarray, nearest: np.ndarray, signed: np.ndarray) -> np.ndarray:
    """Feature anchors (m, 3) of the ``surface`` feature: the surface point outside, its mirror ``2 x - s`` inside.

    Parameters
    ----------
    points: (m, 3) tool positions, m. nearest: (m, 3) nearest surface points, m. signed: (m,) signed distances, m.
    """
    inside = (signed < 0.0)[:, None]
    return np.where(inside, 2.0 * points - nearest, nearest)


def radial_anchors(points: np.ndarray, signed: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Feature anchors (m, 3) of the ``radial`` feature: ``f = |phi| (x - c) / |x - c|``.

    The feature has the surface distance as its length and the direction from the object's centre,
    like the paper's point feature: in front of a flat face it still pushes the tool sideways,
    where the surface normal alone would hold it (a stable local minimum of the distance field).

    Parameters
    ----------
    points: (m, 3) tool positions, m. signed: (m,) signed distances, m. centre: (3,) object centre, m.
    """
    v = points - centre
    n = np.linalg.norm(v, axis=1, keepdims=True)
    u = np.where(n > 1e-12, v / np.maximum(n, 1e-300), np.array([1.0, 0.0, 0.0]))
    return points - np.abs(signed)[:, None] * u


#: m: within this of the path's line through the object's centre, the object's own side decides which
#: way a head-on tool goes round (:func:`tiebreak_anchors`)
TIE_WIDTH = 0.002
#: the tie-break acts only where the surface normal is within this angle of straight back along the path
HEAD_ON_ANGLE = np.radians(25.0)


def tiebreak_anchors(points: np.ndarray, nearest: np.ndarray, signed: np.ndarray, centre: np.ndarray,
                     along: np.ndarray, side: np.ndarray) -> np.ndarray:
    """Anchors (m, 3) of the ``surface`` feature with a tie-break by the path direction.

    In front of a flat face met head-on, the surface normal points straight back along the path: a
    repelling term then only pushes the tool back and the tracking term forward, and the tool
    stalls against the face (a stable equilibrium), or punches through it once the tracking error
    has grown enough. Here the feature keeps its length (the surface distance ``phi``, so the
    term's value is unchanged) but its direction leans sideways by how head-on the face is met:
    ``u = unit(n + h l)`` with ``n`` the outward normal, ``h`` rising from 0 where ``n`` is
    :data:`HEAD_ON_ANGLE` off straight back along the path to 1 head-on (0 beside or behind the
    object, where the feature is the plain surface feature) and ``l`` the unit lateral direction:
    the tool's offset from the path's line through the object's centre, plus ``TIE_WIDTH * side``
    so that a tool exactly on that line goes the object's way round ``side`` and the direction is
    continuous everywhere but on one line (offset ``-TIE_WIDTH * side``). Inside the object the mirrored anchor stands.

    Parameters
    ----------
    points: (m, 3) tool positions, m. nearest: (m, 3) nearest surface points, m. signed: (m,) signed
        distances, m. centre: (3,) the object's centre, m. along: (3,) unit direction of the nominal
        path where it passes the object. side: (3,) unit, perpendicular to ``along``: the way round
        for a tool on the centre line.
    """
    base = anchors_from_nearest(points, nearest, signed)
    f = points - nearest
    dist = np.linalg.norm(f, axis=1)
    ok = (signed > 0.0) & (dist > 1e-12)
    if not np.any(ok):
        return base
    n = f[ok] / dist[ok, None]
    cos0 = np.cos(HEAD_ON_ANGLE)
    head_on = np.clip((-(n @ along) - cos0) / (1.0 - cos0), 0.0, 1.0)
    v = points[ok] - centre
    lateral = v - np.outer(v @ along, along) + TIE_WIDTH * side
    ln = np.linalg.norm(lateral, axis=1, keepdims=True)
    lat = np.where(ln > 1e-12, lateral / np.maximum(ln, 1e-300), 0.0)
    u = n + head_on[:, None] * lat
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-300)
    out = base.copy()
    out[ok] = points[ok] - signed[ok, None] * u
    return out


def way_round(shape: Shape, along: np.ndarray, toward: np.ndarray) -> np.ndarray:
    """The unit direction (3,) perpendicular to ``along`` (3,) in which a head-on tool passes ``shape``.

    The shortest way round: of the object's own axes, the one across the path (its projection
    perpendicular to ``along`` at least half its length) on which the object is thinnest; a
    sphere (or an object met along its only thin axis) takes ``toward`` (3,), the path frame's
    axis across the path. Deterministic, so that every control step picks the same side.
    """
    a = np.asarray(along, float)
    R = np.eye(3) if shape.rotation is None else shape.rotation
    best, best_extent = None, np.inf
    if shape.kind != "sphere":
        half = shape.local_half_extents
        for k in range(3):
            axis = R[:, k] - (R[:, k] @ a) * a
            if np.linalg.norm(axis) >= 0.5 and half[k] < best_extent - 1e-12:
                best, best_extent = axis / np.linalg.norm(axis), half[k]
    if best is None:
        t = np.asarray(toward, float) - (np.asarray(toward, float) @ a) * a
        best = t / np.linalg.norm(t) if np.linalg.norm(t) > 1e-12 else np.cross(a, np.eye(3)[int(np.argmin(np.abs(a)))])
        best = best / np.linalg.norm(best)
    return best

