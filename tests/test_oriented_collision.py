"""Oriented obstacles in the FCL world: distances of the tip and the shaft to turned boxes,
cylinders, capsules and meshes against analytic values (within 0.1 mm), certified bounds, and a
scene clear with the right orientation that collides with the axis-aligned one; a detection's
orientation placing the class geometry (detected box or the class's) in the perception's world."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
import yaml
from scipy.optimize import minimize_scalar
from scipy.spatial.transform import Rotation
from wary.controller.formats.scene import load_scene
from wary.controller.geometry.collision import SHAFT, TIP, CollisionWorld, ToolModel
from wary.controller.geometry.features import NearestPoints
from wary.controller.geometry.shapes import Shape
from wary.controller.obstacles.terms import HorizonObstacles
from wary.controller.planning.plan import scene_obstacles
from wary.controller.service.frames import TaskFrame
from wary.controller.service.perception import PerceptionHint, SceneBuilder
from wary.controller.wire import codec
from wary.controller.wire.detections import DetectionTable
from wary.obstacle_classes.catalogue import load_catalogue
from wary.obstacle_classes.registry import Registry

from tests.test_oriented_obstacles import DOWN, PLANK_SCENE, TOL, make_wall_catalogue, random_rotation

TOOL = ToolModel(tip_radius=0.004, shaft_radius=0.0042)
FRAME = "PSM1_base"


@pytest.fixture(scope="module")
def wall_catalogue(tmp_path_factory):
    return make_wall_catalogue(tmp_path_factory)


def box_distance(half, q):
    """Analytic distance from local points q (m, 3) to a box of half extents ``half``, 0 inside."""
    return np.linalg.norm(q - np.clip(q, -half, half), axis=-1)


def segment_distance_to(f, a, b) -> float:
    """The smallest of a convex distance function f along the segment ab (bounded 1-D search)."""
    res = minimize_scalar(lambda t: f(a + t * (b - a)), bounds=(0.0, 1.0), method="bounded",
                          options={"xatol": 1e-10})
    return float(min(res.fun, f(a), f(b)))




@pytest.mark.parametrize("seed", range(8))
def test_fcl_tip_and_shaft_distances_to_an_oriented_box_match_the_analytic_value(seed):
    rng = np.random.default_rng(seed)
    R = random_rotation(rng)
    half = rng.uniform(0.005, 0.03, 3)
    centre = np.array([0.0, 0.0, -0.12]) + rng.uniform(-0.03, 0.03, 3)
    margin = 0.003
    world = CollisionWorld([Shape("box", centre, half, rotation=R)], np.array([margin]), TOOL, 3)
    for _ in range(10):
        tip = centre + rng.uniform(-0.07, 0.07, 3)
        q = (tip - centre) @ R
        d = float(box_distance(half, q))
        if d < 0.006:  # penetration: FCL reports 0 there, no analytic comparison
            continue
        assert world.clearance(TIP, tip, 0) == pytest.approx(d - TOOL.tip_radius - margin, abs=TOL)
        # the shaft: the segment from the RCM (the origin) to the tip
        shaft = segment_distance_to(lambda x: float(box_distance(half, ((x - centre) @ R)[None])[0]), np.zeros(3), tip)
        if shaft > 0.006:
            assert world.clearance(SHAFT, tip, 0) == pytest.approx(shaft - TOOL.shaft_radius - margin, abs=TOL)


@pytest.mark.parametrize("seed", range(6))
def test_fcl_distances_to_an_oriented_cylinder_and_capsule_match_the_analytic_value(seed):
    rng = np.random.default_rng(100 + seed)
    R = random_rotation(rng)
    r, h = rng.uniform(0.005, 0.015), rng.uniform(0.01, 0.04)  # radius, half length along the object's z
    centre = np.array([0.02, -0.01, -0.13])
    axis = R[:, 2]

    def cylinder(x):
        v = x - centre
        z = v @ axis
        rho = np.linalg.norm(v - z * axis)
        dr, dz = max(rho - r, 0.0), max(abs(z) - h, 0.0)
        return float(np.hypot(dr, dz))

    def capsule(x):
        v = x - centre
        z = np.clip(v @ axis, -h, h)
        return max(float(np.linalg.norm(v - z * axis)) - r, 0.0)

    for kind, f in (("cylinder", cylinder), ("capsule", capsule)):
        world = CollisionWorld([Shape(kind, centre, [r, h, 0.0], rotation=R)], np.zeros(1), TOOL, 3)
        checked = 0
        for _ in range(12):
            tip = centre + rng.uniform(-0.08, 0.08, 3)
            d = f(tip)
            if d > 0.006:
                checked += 1
                assert world.clearance(TIP, tip, 0) == pytest.approx(d - TOOL.tip_radius, abs=TOL), kind
            shaft = segment_distance_to(f, np.zeros(3), tip)
            if shaft > 0.006:
                assert world.clearance(SHAFT, tip, 0) == pytest.approx(shaft - TOOL.shaft_radius, abs=TOL), kind
        assert checked > 3


@pytest.mark.parametrize("seed", range(4))
def test_the_bounds_of_oriented_shapes_stay_below_the_exact_clearance(seed):
    rng = np.random.default_rng(200 + seed)
    shapes = [Shape("box", rng.uniform(-0.05, 0.05, 3) + DOWN, rng.uniform(0.005, 0.03, 3),
                    rotation=random_rotation(rng)),
              Shape("cylinder", rng.uniform(-0.05, 0.05, 3) + DOWN, [0.01, 0.03, 0.0],
                    rotation=random_rotation(rng)),
              Shape("capsule", rng.uniform(-0.05, 0.05, 3) + DOWN, [0.008, 0.02, 0.0],
                    rotation=random_rotation(rng))]
    world = CollisionWorld(shapes, np.full(3, 0.002), TOOL, 3)
    P = rng.uniform(-0.08, 0.08, (20, 3)) + DOWN
    lb = world.lower_bounds(P)
    for part in (TIP, SHAFT):
        for k in range(P.shape[0]):
            for o in range(3):
                assert lb[part, k, o] <= world.clearance(part, P[k], o) + 1e-9
    # the check's minimum is FCL's exact answer, whatever the bounds
    res = world.check(P)
    exact = min(world.clearance(part, P[k], o) for part in (TIP, SHAFT) for k in range(20) for o in range(3))
    assert res.min_clearance == pytest.approx(max(exact, -0.002), abs=1e-9)


def test_an_oriented_mesh_is_placed_in_its_own_axes():
    box = trimesh.creation.box(extents=[0.06, 0.01, 0.02])
    R = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    shape = Shape("mesh", np.array([0.05, 0.0, -0.1]), vertices=np.asarray(box.vertices, float),
                  faces=np.asarray(box.faces, np.int64), rotation=R)
    world = CollisionWorld([shape], np.zeros(1), ToolModel(tip_radius=1e-9), 3)
    # turned 90 degrees about z, the long side runs along y: 3 cm to its end along y, 0.5 cm across x
    assert world.clearance(TIP, shape.centre + np.array([0.0, 0.05, 0.0]), 0) == pytest.approx(0.02, abs=TOL)
    assert world.clearance(TIP, shape.centre + np.array([0.03, 0.0, 0.0]), 0) == pytest.approx(0.025, abs=TOL)
    s, phi = NearestPoints([shape]).exact(0, np.array([shape.centre + np.array([0.03, 0.0, 0.0])]))
    assert phi[0] == pytest.approx(0.025, abs=1e-9) and np.allclose(s[0], shape.centre + np.array([0.005, 0.0, 0.0]))
    assert np.allclose(shape.half_extents, [0.005, 0.03, 0.01])


@pytest.mark.parametrize(("extra", "collides"), [
    ("", True),                                               # axis-aligned: the plank crosses the path
    (", yaw: 90", False),                                     # turned along the path, 2 cm beside it
    (", orientation: [0.0, 0.0, 0.7071068, 0.7071068]", False),  # the same as a quaternion
    (", yaw: 45", True),
])
def test_a_scene_is_clear_with_the_right_orientation_and_collides_with_the_axis_aligned_one(
        tmp_path, wall_catalogue, extra, collides):
    path = tmp_path / "plank.yaml"
    path.write_text(PLANK_SCENE.format(extra=extra))
    scene = load_scene(path)
    line = np.linspace(scene.start, scene.goal, 41)
    ho = HorizonObstacles(scene_obstacles(scene), wall_catalogue, 3, 40, tool=ToolModel(shaft=False))
    check = ho.check(line)
    assert check.collides == collides, check
    if not collides:  # 2 cm from the plank's centre plane: 2 - 0.5 cm, less the tip and the margin
        assert check.min_clearance == pytest.approx(0.020 - 0.005 - 0.004 - 0.003, abs=TOL)


@pytest.mark.parametrize("kind", ["box", "cylinder", "capsule"])
def test_the_features_of_an_oriented_shape_agree_with_fcl(kind):
    rng = np.random.default_rng(7)
    R = random_rotation(rng)
    dims = [0.02, 0.01, 0.015] if kind == "box" else [0.01, 0.025, 0.0]
    shape = Shape(kind, np.array([0.01, 0.02, -0.1]), dims, rotation=R)
    P = shape.centre + rng.uniform(-0.06, 0.06, (200, 3))
    _, phi = NearestPoints([shape]).exact(0, P)
    world = CollisionWorld([shape], np.zeros(1), ToolModel(tip_radius=1e-9), 3)
    for p, d in zip(P[phi > 0.002][:20], phi[phi > 0.002][:20], strict=False):
        assert world.clearance(TIP, p, 0) == pytest.approx(d, abs=TOL)


@pytest.fixture(scope="module")
def plank_catalogue(tmp_path_factory):
    root = tmp_path_factory.mktemp("classes")
    (root / "obstacle_classes").mkdir()
    doc = {"name": "plank", "plugin": "keepout", "parameters": {"weight": 100.0, "margin": 0.002},
           "geometry": {"type": "box", "size": [0.01, 0.10, 0.04]}, "safety_margin": 0.003}
    (root / "obstacle_classes" / "plank.yaml").write_text(yaml.safe_dump(doc))
    return load_catalogue(root, registry=Registry())


@pytest.mark.parametrize("use_size", [False, True])
def test_a_detection_orientation_places_the_geometry_in_the_object_axes(plank_catalogue, use_size):
    R = Rotation.from_euler("zyx", [90.0, 20.0, 0.0], degrees=True)
    q = R.as_quat()  # [x, y, z, w]
    centre = np.array([0.05, 0.0, -0.12])
    size = np.array([0.01, 0.10, 0.04]) if use_size else np.zeros(3)  # the detected box, or the class's
    det = codec.Detection("plank", centre, size, orientation=q, id="plank_0")
    builder = SceneBuilder(plank_catalogue, TaskFrame(3), 10, None, None, None)
    scene = builder.build(DetectionTable.of([det], 1.0, FRAME), PerceptionHint(tool=np.array([0.0, 0.0, -0.12])), 1)
    (shape,) = scene.world.shapes
    assert np.allclose(shape.rotation, R.as_matrix())
    # 3 cm from the centre along the object's own x (the plank's 1 cm thin side): 2.5 cm from its face
    tip = centre + 0.03 * R.as_matrix()[:, 0]
    expected = 0.025 - 0.004 - 0.003  # less the tip radius and the class's safety margin
    assert scene.world.clearance(0, tip, 0) == pytest.approx(expected, abs=1e-4)
    # the same point is inside the axis-aligned plank's keep-out
    flat = builder.build(DetectionTable.of([codec.Detection("plank", centre, size, id="plank_0")], 1.0, FRAME),
                         PerceptionHint(tool=np.array([0.0, 0.0, -0.12])), 2)
    assert flat.world.clearance(0, tip, 0) < 0.0
    assert np.allclose(scene.orientations[0], q)
