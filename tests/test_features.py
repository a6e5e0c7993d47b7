"""Shape-aware features: nearest points agree with closed forms and with FCL (hypothesis)."""

from __future__ import annotations

import fcl
import numpy as np
import trimesh
from hypothesis import given
from hypothesis import strategies as st
from wary.controller.geometry.collision import fcl_geometry
from wary.controller.geometry.features import NearestPoints, anchors_from_nearest, radial_anchors
from wary.controller.geometry.shapes import Shape

coord = st.floats(-0.1, 0.1, allow_nan=False)
point = st.tuples(coord, coord, coord).map(np.array)
size = st.floats(0.002, 0.05)


def fcl_point_distance(shape: Shape, p: np.ndarray) -> float:
    """Independent FCL distance from a point to a shape placed at its centre."""
    obj = fcl.CollisionObject(fcl_geometry(shape), fcl.Transform(shape.centre))
    pt = fcl.CollisionObject(fcl.Sphere(0.0), fcl.Transform(p))
    return max(float(fcl.distance(obj, pt, fcl.DistanceRequest(), fcl.DistanceResult())), 0.0)


@given(centre=point, r=size, p=point)
def test_sphere_nearest_point(centre, r, p):
    shape = Shape("sphere", centre, [r, 0, 0])
    s, phi = NearestPoints([shape]).exact(0, p[None])
    v = p - centre
    dist = np.linalg.norm(v)
    if dist > 1e-9:
        np.testing.assert_allclose(s[0], centre + r * v / dist, atol=1e-12)
    np.testing.assert_allclose(phi[0], dist - r, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(s[0] - centre), r, atol=1e-12)
    np.testing.assert_allclose(max(phi[0], 0.0), fcl_point_distance(shape, p), atol=1e-9)


@given(centre=point, half=st.tuples(size, size, size).map(np.array), p=point)
def test_box_nearest_point(centre, half, p):
    shape = Shape("box", centre, half)
    s, phi = NearestPoints([shape]).exact(0, p[None])
    q = p - centre
    if np.any(np.abs(q) > half):
        np.testing.assert_allclose(s[0], centre + np.clip(q, -half, half), atol=1e-12)
        np.testing.assert_allclose(phi[0], np.linalg.norm(q - np.clip(q, -half, half)), atol=1e-12)
    else:
        slack = half - np.abs(q)
        np.testing.assert_allclose(phi[0], -slack.min(), atol=1e-12)
        # on the surface: on one face, inside the others
        on_face = np.isclose(np.abs(s[0] - centre), half, atol=1e-12)
        assert on_face.any() and np.all(np.abs(s[0] - centre) <= half + 1e-12)
        np.testing.assert_allclose(np.linalg.norm(s[0] - p), slack.min(), atol=1e-12)
    np.testing.assert_allclose(max(phi[0], 0.0), fcl_point_distance(shape, p), atol=1e-9)


@given(half=st.tuples(size, size, size).map(np.array), p=point)
def test_box_mesh_via_fcl_agrees_with_the_closed_form(half, p):
    mesh = trimesh.creation.box(extents=2 * half)
    centre = np.array([0.01, -0.02, 0.03])
    as_mesh = Shape("mesh", centre, vertices=np.asarray(mesh.vertices), faces=np.asarray(mesh.faces))
    as_box = Shape("box", centre, half)
    field = NearestPoints([as_mesh, as_box])
    s_m, phi_m = field.exact(0, p[None])
    s_b, phi_b = field.exact(1, p[None])
    assert field.fcl_calls == 1
    np.testing.assert_allclose(phi_m, phi_b, atol=1e-7)
    slack = np.sort(half - np.abs(p - centre))
    if phi_b[0] > 1e-6 or slack[1] - slack[0] > 1e-6:
        # (inside, where two faces are equally near, either answer is right; the distance still agrees)
        np.testing.assert_allclose(s_m, s_b, atol=1e-7)


@given(r=size, half_len=size, p=point)
def test_cylinder_and_capsule_distances_agree_with_fcl(r, half_len, p):
    for kind in ("cylinder", "capsule"):
        shape = Shape(kind, np.zeros(3), [r, half_len, 0])
        s, phi = NearestPoints([shape]).exact(0, p[None])
        np.testing.assert_allclose(max(phi[0], 0.0), fcl_point_distance(shape, p), atol=1e-7)
        np.testing.assert_allclose(np.linalg.norm(s[0] - p), abs(phi[0]), atol=1e-12)


def test_icosphere_mesh_signs_and_nearest_points():
    ico = trimesh.creation.icosphere(subdivisions=3, radius=0.03)
    shape = Shape("mesh", np.array([0.1, 0.0, 0.0]), vertices=np.asarray(ico.vertices), faces=np.asarray(ico.faces))
    field = NearestPoints([shape])
    pts = np.array([[0.18, 0.0, 0.0], [0.1, 0.05, 0.0], [0.11, 0.0, 0.0], [0.1, 0.0, -0.01]])
    s, phi = field.exact(0, pts)
    np.testing.assert_allclose(phi, [0.05, 0.02, -0.02, -0.02], atol=1e-3)  # a polyhedron, not a sphere
    np.testing.assert_allclose(np.linalg.norm(s - shape.centre, axis=1), 0.03, atol=1e-3)


def test_horizon_on_a_mesh_keeps_the_fcl_budget():
    mesh = trimesh.creation.box(extents=(0.06, 0.02, 0.02))
    centre = np.array([0.1, 0.02, 0.0])
    shape = Shape("mesh", centre, vertices=np.asarray(mesh.vertices), faces=np.asarray(mesh.faces))
    field = NearestPoints([shape, Shape("box", centre, [0.03, 0.01, 0.01])])
    P = np.column_stack([np.linspace(0.08, 0.12, 31), np.zeros(31), np.zeros(31)])  # along the bottom face
    s, phi, calls = field.horizon(0, P, reach=np.inf, budget=5)
    assert calls == 5 == field.fcl_calls
    s_exact, phi_exact = field.exact(1, P)
    np.testing.assert_allclose(s, s_exact, atol=1e-9)  # the tangent plane is exact on a flat face
    np.testing.assert_allclose(phi, phi_exact, atol=1e-9)
    # beyond the term's reach no query is made
    far = P + np.array([0.0, -0.5, 0.0])
    _, _, calls = field.horizon(0, far, reach=0.05, budget=5)
    assert calls == 0


def test_anchor_rules_point_the_feature_outward():
    centre = np.zeros(3)
    field = NearestPoints([Shape("box", centre, [0.02, 0.01, 0.01])])
    P = np.array([[0.0, 0.03, 0.0], [0.0, 0.005, 0.0]])  # outside above, inside near the top face
    s, phi = field.exact(0, P)
    f = P - anchors_from_nearest(P, s, phi)
    np.testing.assert_allclose(f, [[0, 0.02, 0], [0, 0.005, 0]], atol=1e-12)
    f_radial = P - radial_anchors(P, phi, centre)
    np.testing.assert_allclose(np.linalg.norm(f_radial, axis=1), np.abs(phi), atol=1e-12)
    P2 = np.array([[-0.04, 0.005, 0.0]])  # in front of the -x face, a little above the centre line
    s2, phi2 = field.exact(0, P2)
    assert (P2 - anchors_from_nearest(P2, s2, phi2))[0, 1] == 0.0  # the surface normal: no sideways push
    assert (P2 - radial_anchors(P2, phi2, centre))[0, 1] > 0.0  # radial: pushes it up and around
