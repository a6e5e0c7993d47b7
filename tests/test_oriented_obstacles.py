"""Oriented obstacles: scenes' orientations (checked), shapes and features in the object's own axes,
class Gaussians in ``frame: object``. The FCL world's side is tests/test_oriented_collision.py."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation
from wary.controller.base.errors import InputError
from wary.controller.formats.scene import load_scene
from wary.controller.geometry.features import NearestPoints
from wary.controller.geometry.shapes import Shape, nearest_on_shape, rotation_of
from wary.controller.obstacles.terms import HorizonObstacles, SceneObstacle, object_frame
from wary.obstacle_classes.catalogue import load_catalogue
from wary.obstacle_classes.registry import Registry

TOL = 1e-4  # m: FCL against the analytic value
DOWN = np.array([0.0, 0.0, -0.12])  # m: 12 cm below the RCM, where the tool works


def random_rotation(rng) -> np.ndarray:
    return Rotation.random(random_state=rng).as_matrix()


@pytest.mark.parametrize("kind", ["box", "cylinder", "capsule"])
def test_features_of_an_oriented_shape_are_its_nearest_surface_points(kind):
    rng = np.random.default_rng(7)
    R = random_rotation(rng)
    dims = [0.02, 0.01, 0.015] if kind == "box" else [0.01, 0.025, 0.0]
    shape = Shape(kind, np.array([0.01, 0.02, -0.1]), dims, rotation=R)
    P = shape.centre + rng.uniform(-0.06, 0.06, (200, 3))
    s, phi = NearestPoints([shape]).exact(0, P)
    # the nearest point is on the surface (analytic in the object's frame) and |phi| is the distance to it
    local = (s - shape.centre) @ R
    if kind == "box":
        on_surface = np.min(np.abs(np.abs(local) - np.asarray(dims)), axis=1)
        assert np.max(on_surface) < 1e-12
    assert np.allclose(np.abs(phi), np.linalg.norm(P - s, axis=1), atol=1e-12)
    # the same as the axis-aligned shape's, turned: the frame is what changed
    s0, phi0 = nearest_on_shape(Shape(kind, np.zeros(3), dims), (P - shape.centre) @ R)
    assert np.allclose(phi, phi0) and np.allclose(s, s0 @ R.T + shape.centre)


def test_rotation_of_rejects_non_unit_and_non_finite_quaternions():
    assert rotation_of([0.0, 0.0, 0.0, 1.0]) is None
    assert np.allclose(rotation_of([0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]) @ [1, 0, 0], [0, 1, 0])
    for bad in ([0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.5, 0.5], [np.nan, 0, 0, 1], [0, 0, np.inf, 1], [1, 1, 1, 1]):
        with pytest.raises(ValueError, match="orientation"):
            rotation_of(bad)
    with pytest.raises(ValueError, match="rotation"):
        Shape("box", np.zeros(3), [0.01, 0.01, 0.01], rotation=np.diag([1.0, 1.0, -1.0]))


@pytest.fixture(scope="module")
def wall_catalogue(tmp_path_factory):
    return make_wall_catalogue(tmp_path_factory)


def make_wall_catalogue(tmp_path_factory):
    """A 'plank' class: a box 10 cm x 1 cm x 4 cm (long along its own y), 3 mm margin; and a Gaussian
    'ridge' class elongated along its own x (frame: object)."""
    root = tmp_path_factory.mktemp("classes")
    (root / "obstacle_classes").mkdir()
    docs = [{"name": "plank", "plugin": "keepout", "parameters": {"weight": 100.0, "margin": 0.002},
             "geometry": {"type": "box", "size": [0.01, 0.10, 0.04]}, "safety_margin": 0.003},
            {"name": "ridge", "plugin": "gaussian", "parameters": {
                "weight": 5.0, "frame": "object",
                "covariance": [[0.0016, 0.0, 0.0], [0.0, 0.0001, 0.0], [0.0, 0.0, 0.0001]]}}]
    for doc in docs:
        (root / "obstacle_classes" / f"{doc['name']}.yaml").write_text(yaml.safe_dump(doc))
    return load_catalogue(root, registry=Registry())


PLANK_SCENE = """
start: [0.0, 0.02, -0.12]
goal: [0.10, 0.02, -0.12]
obstacles:
  - {{class: plank, position: [0.05, 0.0, -0.12]{extra}}}
"""


def test_a_gaussian_in_frame_object_turns_with_the_object(wall_catalogue):
    yaw = np.radians(30.0)
    q = np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])
    ho = HorizonObstacles([SceneObstacle("ridge", np.array([0.0, 0.0, -0.1]), orientation=q),
                           SceneObstacle("ridge", np.array([0.05, 0.0, -0.1]))], wall_catalogue, 3, 5)
    R = Rotation.from_quat(q).as_matrix()
    local = np.linalg.inv(np.diag([0.0016, 0.0001, 0.0001]))
    assert np.allclose(ho.precision[0], R @ local @ R.T)
    assert np.allclose(ho.precision[1], local)  # no orientation: the base frame's axes
    # a planar task sees the yaw
    F = object_frame(R, 2)
    assert np.allclose(F, [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])


BAD_ORIENTATIONS = [
    ("orientation: [0.0, 0.0, 0.0, 0.0]", "unit quaternion"),
    ("orientation: [0.0, 0.0, 0.5, 0.5]", "unit quaternion"),
    ("orientation: [.nan, 0.0, 0.0, 1.0]", "finite quaternion"),
    ("orientation: [0.0, .inf, 0.0, 1.0]", "finite quaternion"),
    ("orientation: [0.0, 0.0, 1.0]", "orientation"),
    ("orientation: [0.0, 0.0, 0.0, 1.0, 0.0]", "orientation"),
    ("orientation: [a, b, c, d]", "orientation"),
    ("yaw: .nan", "finite angle"),
    ("yaw: [1, 2]", "yaw"),
    ("yaw: 10, orientation: [0.0, 0.0, 0.0, 1.0]", "not both"),
]


@pytest.mark.parametrize(("extra", "why"), BAD_ORIENTATIONS)
def test_a_scene_with_a_bad_orientation_is_an_error_naming_the_file_and_field(tmp_path, extra, why):
    path = tmp_path / "bad.yaml"
    path.write_text(PLANK_SCENE.format(extra=", " + extra))
    with pytest.raises(InputError) as info:
        load_scene(path)
    msg = str(info.value)
    assert str(path) in msg and "obstacles[0]" in msg and why in msg, msg


def test_fuzzed_quaternions_are_accepted_exactly_when_unit_and_finite(tmp_path):
    rng = np.random.default_rng(3)
    path = tmp_path / "fuzz.yaml"
    for i in range(60):
        q = rng.normal(size=4)
        kind = i % 4
        if kind == 0:
            q /= np.linalg.norm(q)  # a unit quaternion: accepted
        elif kind == 1:
            q *= rng.uniform(1.01, 3.0) / np.linalg.norm(q)  # too long
        elif kind == 2:
            q *= rng.uniform(0.0, 0.99) / np.linalg.norm(q)  # too short
        else:
            q[rng.integers(4)] = rng.choice([np.nan, np.inf, -np.inf])
        text = yaml.safe_dump([float(c) for c in q], default_flow_style=True).strip()
        path.write_text(PLANK_SCENE.format(extra=f", orientation: {text}"))
        if kind == 0:
            scene = load_scene(path)
            assert np.allclose(np.abs(scene.obstacles[0].quaternion), np.abs(q))
        else:
            with pytest.raises(InputError, match=r"obstacles\[0\]\.orientation"):
                load_scene(path)
