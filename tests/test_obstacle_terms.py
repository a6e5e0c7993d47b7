"""The ObstacleSet builder: anchors are the nearest points at the predicted positions, FCL calls are bounded."""

from __future__ import annotations

import numpy as np
import trimesh
import yaml
from wary.controller.geometry.shapes import embed
from wary.controller.obstacles.terms import HorizonObstacles, SceneObstacle, predicted_from_plan, psd_project
from wary.controller.problem.reward import KIND_GAUSSIAN
from wary.obstacle_classes.catalogue import load_catalogue
from wary.obstacle_classes.registry import Registry


def test_anchors_are_nearest_surface_points_in_3d_and_2d():
    cat = load_catalogue(registry=Registry())
    H = 10
    for dim in (2, 3):
        pos = np.array([0.05, 0.0, -0.1])[:dim]
        ho = HorizonObstacles([SceneObstacle("cat", pos)], cat, dim, H)  # a 15 mm sphere
        X0 = np.zeros((H + 1, dim))
        X0[:, 0] = np.linspace(0.0, 0.03, H + 1)
        if dim == 3:
            X0[:, 2] = -0.1
        obs = ho.build(X0)
        assert obs.kind[0] == KIND_GAUSSIAN and obs.anchors.shape == (H + 1, 1, dim)
        expected = np.zeros((H + 1, dim))
        expected[:, 0] = 0.05 - 0.015
        if dim == 3:
            expected[:, 2] = -0.1
        np.testing.assert_allclose(obs.anchors[:, 0], expected, atol=1e-12)


def test_mesh_features_respect_the_fcl_budget(tmp_path):
    folder = tmp_path / "obstacle_classes"
    folder.mkdir()
    trimesh.creation.icosphere(subdivisions=2, radius=0.02).export(folder / "ball.stl")
    for name in ("ball", "ball2"):
        doc = {"name": name, "plugin": "gaussian", "parameters": {"weight": 5.0, "covariance": [[4e-4, 0], [0, 4e-4]]},
               "geometry": {"type": "mesh", "file": "ball.stl"}}
        (folder / f"{name}.yaml").write_text(yaml.safe_dump(doc))
    cat = load_catalogue(tmp_path, registry=Registry())
    H = 30
    obstacles = [SceneObstacle("ball", np.array([0.05, 0.03])), SceneObstacle("ball2", np.array([0.0, 0.04]))]
    ho = HorizonObstacles(obstacles, cat, 2, H, fcl_budget=10)
    X0 = np.column_stack([np.linspace(0.0, 0.1, H + 1), np.zeros(H + 1)])
    obs = ho.build(X0)
    assert 0 < ho.fcl_calls <= 10
    # Queried steps lie on the ball's surface (within the polyhedron's faceting); the others are on
    # the tangent plane of the nearest queried step, off the curved surface by at most ~delta^2 / 2R.
    r = np.linalg.norm(embed(obs.anchors[:, 0]) - ho.shapes[0].centre, axis=1)
    assert np.sum(np.abs(r - 0.02) < 1.5e-3) >= 5
    np.testing.assert_allclose(r, 0.02, atol=3e-3)


def test_shifted_plan_and_psd_projection():
    plan = np.column_stack([np.arange(5.0), np.zeros(5), np.ones(5), np.ones(5)])
    np.testing.assert_allclose(predicted_from_plan(plan, 2)[:, 0], [1, 2, 3, 4, 4])
    H = np.array([[[1.0, 0.0], [0.0, -2.0]], [[0.0, 3.0], [1.0, 0.0]]])
    P = psd_project(H)
    assert np.all(np.linalg.eigvalsh(P) >= -1e-12)
    np.testing.assert_allclose(P[0], [[1.0, 0.0], [0.0, 0.0]])


def test_moving_an_obstacle_matches_a_fresh_builder():
    cat = load_catalogue(registry=Registry())
    H = 10
    X0 = np.column_stack([np.linspace(0.0, 0.1, H + 1), np.zeros(H + 1)])
    ho = HorizonObstacles([SceneObstacle("chair", np.array([0.05, 0.03]))], cat, 2, H)
    ho.move(0, np.array([0.06, -0.025]))
    fresh = HorizonObstacles([SceneObstacle("chair", np.array([0.06, -0.025]))], cat, 2, H)
    np.testing.assert_allclose(ho.build(X0).anchors, fresh.build(X0).anchors)
    a, b = ho.check(X0), fresh.check(X0)
    assert a.first_collision == b.first_collision and np.isclose(a.min_clearance, b.min_clearance)
