"""Obstacle shapes and their exact nearest points, in numpy.

A :class:`Shape` is an obstacle's geometry placed in the arm base frame: centred on the
obstacle's position, in the object's own axes (``rotation``, the columns being the object's axes
in the base frame; None: the base frame's). Primitives (sphere, box, cylinder, capsule; cylinder
and capsule axes along the object's z, as in FCL) have closed-form nearest points here, computed in
the object's frame (:func:`nearest_on_shape`); meshes are answered by FCL in :mod:`.features`. A
point obstacle is a sphere of radius zero.

Planar (2-D) tasks live in the plane z = 0 through each obstacle's centre: positions (x, y) embed
as (x, y, 0) relative to the obstacle, and features are the in-plane part of the 3-D vector.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

PRIMITIVES = ("sphere", "box", "cylinder", "capsule")


@dataclass(frozen=True)
class Shape:
    """An obstacle's geometry in the arm base frame.

    Parameters
    ----------
    kind: "sphere", "box", "cylinder", "capsule" or "mesh" (a point obstacle is a sphere of radius 0).
    centre: (3,) position of the object's centre, m.
    dims: (3,) sphere (radius, 0, 0); box half extents (x, y, z); cylinder and capsule
        (radius, half length along z, 0); unused for a mesh. m.
    vertices: (V, 3) mesh vertices relative to ``centre`` in the object's axes, m. faces: (F, 3) int64 triangles.
    rotation: (3, 3) the object's axes in the base frame (columns), a rotation matrix; None (or the
        identity) for the base frame's axes. A sphere ignores it.
    """

    kind: str
    centre: np.ndarray
    dims: np.ndarray = field(default_factory=lambda: np.zeros(3))
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None
    rotation: np.ndarray | None = None

    def __post_init__(self):
        if self.kind not in (*PRIMITIVES, "mesh"):
            raise ValueError(f"shape: unknown kind {self.kind!r}")
        object.__setattr__(self, "centre", np.asarray(self.centre, float).reshape(3))
        object.__setattr__(self, "dims", np.asarray(self.dims, float).reshape(3))
        if self.kind == "mesh" and (self.vertices is None or self.faces is None):
            raise ValueError("shape: a mesh needs vertices and faces")
        if self.rotation is not None:
            R = np.asarray(self.rotation, float).reshape(3, 3)
            if not (np.all(np.isfinite(R)) and np.allclose(R.T @ R, np.eye(3), atol=1e-9)
                    and np.linalg.det(R) > 0):
                raise ValueError("shape: rotation must be a proper rotation matrix")
            # the identity (or a sphere) is the axis-aligned shape: keep one representation for it
            identity = np.allclose(R, np.eye(3), atol=1e-15) or self.kind == "sphere"
            object.__setattr__(self, "rotation", None if identity else R)

    @property
    def oriented(self) -> bool:
        """True when the object's axes are not the base frame's."""
        return self.rotation is not None

    def to_local(self, points: np.ndarray) -> np.ndarray:
        """Base-frame points (..., 3) m as offsets from ``centre`` in the object's axes, m."""
        q = np.asarray(points, float) - self.centre
        return q if self.rotation is None else q @ self.rotation

    def to_base(self, local: np.ndarray) -> np.ndarray:
        """Offsets (..., 3) in the object's axes back to base-frame points, m (the inverse of :meth:`to_local`)."""
        q = np.asarray(local, float)
        return (q if self.rotation is None else q @ self.rotation.T) + self.centre

    @classmethod
    def point(cls, centre) -> Shape:
        return cls("sphere", np.asarray(centre, float), np.zeros(3))

    @property
    def half_extents(self) -> np.ndarray:
        """(3,) half extents of the base frame's axis-aligned bounding box about ``centre``, m.

        For an oriented shape, the box of its own box turned into the base frame (``|R| e``); it
        holds the shape (exact for a box's corners, loose for a turned cylinder).
        """
        local = self.local_half_extents
        return local if self.rotation is None else np.abs(self.rotation) @ local

    @property
    def local_half_extents(self) -> np.ndarray:
        """(3,) half extents of the bounding box in the object's own axes, m."""
        r, h = self.dims[0], self.dims[1]
        if self.kind == "sphere":
            return np.full(3, r)
        if self.kind == "box":
            return self.dims.copy()
        if self.kind == "cylinder":
            return np.array([r, r, h])
        if self.kind == "capsule":
            return np.array([r, r, h + r])
        return np.abs(self.vertices).max(axis=0)

    @property
    def bound_kind(self) -> str:
        """The kind whose closed-form bounds (:mod:`.clearance`, in base-frame axes) hold for this shape:
        its own, or ``"mesh"`` (bounding sphere and box) when oriented."""
        return "mesh" if self.rotation is not None else self.kind

    @property
    def bounding_radius(self) -> float:
        """Radius of a sphere about ``centre`` that holds the whole shape, m."""
        if self.kind == "sphere":
            return float(self.dims[0])
        if self.kind == "capsule":
            return float(self.dims[1] + self.dims[0])
        if self.kind == "mesh":
            return float(np.sqrt((self.vertices**2).sum(axis=1)).max())
        return float(np.linalg.norm(self.local_half_extents))

    @property
    def face_normals(self) -> np.ndarray:
        """(F, 3) unit outward normals of a mesh's triangles (right-hand winding)."""
        v = self.vertices[self.faces]
        n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
        return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


def rotation_of(quaternion: np.ndarray, tolerance: float = 1e-3) -> np.ndarray | None:
    """The rotation matrix (3, 3) of a unit quaternion ``[x, y, z, w]`` (4,); None for the identity.

    Raises ValueError for a non-finite quaternion or one whose norm is off 1 by more than ``tolerance``.
    """
    q = np.asarray(quaternion, float).reshape(4)
    if not np.all(np.isfinite(q)):
        raise ValueError("orientation: the quaternion is not finite")
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > tolerance:
        raise ValueError(f"orientation: not a unit quaternion (norm {norm:.6g})")
    q = q / norm
    if max(abs(q[0]), abs(q[1]), abs(q[2])) <= 2e-13:
        # the identity (what most detectors send for an axis-aligned box): R within 1e-12 of I, no scipy call
        # (a scene build meets hundreds of them)
        return None
    R = Rotation.from_quat(q).as_matrix()
    return None if np.allclose(R, np.eye(3), atol=1e-12) else R


def nearest_on_shape(shape: Shape, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest surface points (m, 3) of a primitive ``shape`` to base-frame ``points`` (m, 3); signed distances (m,).

    Computed in the object's frame (:func:`nearest_on_primitive`) and turned back into the base frame, m.
    """
    s, phi = nearest_on_primitive(shape.kind, shape.dims, shape.to_local(points))
    return shape.to_base(s), phi


def embed(points: np.ndarray) -> np.ndarray:
    """Positions (m, d) with d = 2 or 3 as (m, 3), m; planar points get z = 0."""
    p = np.asarray(points, float)
    if p.shape[-1] == 3:
        return p
    out = np.zeros((*p.shape[:-1], 3))
    out[..., : p.shape[-1]] = p
    return out


def nearest_on_primitive(kind: str, dims: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest surface point of a primitive centred at the origin, for each query point.

    Parameters
    ----------
    kind: "sphere", "box", "cylinder" or "capsule". dims: (3,) as :attr:`Shape.dims`, m.
    q: (m, 3) query points relative to the shape's centre, m.

    Returns
    -------
    nearest: (m, 3) nearest points on the surface (for points inside too), m.
    signed: (m,) signed distance, m: positive outside, negative inside.
    """
    q = np.asarray(q, float)
    if kind == "sphere":
        return _sphere(dims[0], q)
    if kind == "box":
        return _box(dims, q)
    if kind == "cylinder":
        return _cylinder(dims[0], dims[1], q)
    if kind == "capsule":
        return _capsule(dims[0], dims[1], q)
    raise ValueError(f"nearest_on_primitive: {kind!r} is not a primitive")


def _unit(v: np.ndarray, fallback: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors of rows of ``v`` and their norms; zero rows take ``fallback`` (3,)."""
    n = np.linalg.norm(v, axis=-1)
    u = np.where((n > 1e-15)[..., None], v / np.maximum(n, 1e-300)[..., None], fallback)
    return u, n


def _sphere(r: float, q: np.ndarray):
    u, n = _unit(q, np.array([1.0, 0.0, 0.0]))
    return r * u, n - r


def _box(e: np.ndarray, q: np.ndarray):
    clamped = np.clip(q, -e, e)
    outside = np.any(np.abs(q) > e, axis=1)
    d_out = np.linalg.norm(q - clamped, axis=1)
    # Inside: the nearest face is along the axis with the least slack.
    slack = e - np.abs(q)
    axis = np.argmin(slack, axis=1)
    rows = np.arange(q.shape[0])
    inner = q.copy()
    side = np.where(q[rows, axis] >= 0.0, 1.0, -1.0)
    inner[rows, axis] = side * e[axis]
    nearest = np.where(outside[:, None], clamped, inner)
    signed = np.where(outside, d_out, -slack[rows, axis])
    return nearest, signed


def _cylinder(r: float, h: float, q: np.ndarray):
    # The problem is a rectangle [0, r] x [-h, h] in (rho, z) swept about the axis.
    u, rho = _unit(np.column_stack([q[:, 0], q[:, 1], np.zeros(q.shape[0])]), np.array([1.0, 0.0, 0.0]))
    z = q[:, 2]
    rect, signed = _box(np.array([r, h, np.inf]), np.column_stack([rho, z, np.zeros_like(z)]))
    rho_n = rect[:, 0]
    return u * rho_n[:, None] + np.column_stack([np.zeros_like(z), np.zeros_like(z), rect[:, 1]]), signed


def _capsule(r: float, h: float, q: np.ndarray):
    axis_pt = np.zeros_like(q)
    axis_pt[:, 2] = np.clip(q[:, 2], -h, h)
    u, n = _unit(q - axis_pt, np.array([1.0, 0.0, 0.0]))
    return axis_pt + r * u, n - r


def segment_point_distance(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Distance from points p to segments ab, row by row (or broadcast), m.

    Parameters
    ----------
    a, b: (..., 3) segment ends, m. p: (..., 3) points, m.
    """
    ab = b - a
    t = np.clip(np.einsum("...i,...i->...", p - a, ab) / np.maximum(np.einsum("...i,...i->...", ab, ab), 1e-300), 0, 1)
    return np.linalg.norm(a + t[..., None] * ab - p, axis=-1)


def box_point_distance(half: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Distance (m,) from points q (m, 3) (relative to the box centre) to a box of half extents (3,); 0 inside."""
    return np.linalg.norm(q - np.clip(q, -half, half), axis=-1)
