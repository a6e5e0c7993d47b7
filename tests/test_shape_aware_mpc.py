"""Shape-aware features in closed loop: a clearance learned around a small object is kept from the
surface of a large mesh object, where the point feature would cut through it."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
import yaml
from wary.controller.geometry.features import NearestPoints
from wary.controller.geometry.shapes import embed
from wary.controller.mpc.closed_loop import run
from wary.controller.mpc.ilqr_solver import ILQRSolver
from wary.controller.mpc.receding import RecedingHorizon, reference_window
from wary.controller.obstacles.terms import HorizonObstacles, SceneObstacle
from wary.controller.problem.limits import Limits
from wary.controller.problem.weights import Weights
from wary.obstacle_classes.catalogue import load_catalogue
from wary.obstacle_classes.registry import Registry

H, DT, T = 30, 0.02, 3.0
PARAMS = {"weight": 6.0, "covariance": [[0.000225, 0.0], [0.0, 0.000225]]}  # the marker's: 15 mm wide
OFFSET = 0.006  # the obstacle's centre sits 6 mm beside the nominal path


def closed_loop(obstacles, catalogue, start=-0.05, goal=0.25):
    """The closed-loop MPC along x from ``start`` to ``goal`` (m) in T seconds, 2-D, Q = 1000 I."""
    n = round(T / DT)
    s = 0.5 - 0.5 * np.cos(np.pi * np.arange(n + 1) / n)
    ref_p = np.column_stack([start + (goal - start) * s, np.zeros(n + 1)])
    ref_v = np.gradient(ref_p, DT, axis=0)
    ctl = RecedingHorizon(
        ILQRSolver(H, DT, 10),
        Weights.isotropic(2, 1e3, 1.0, 1e-3),
        Limits.uniform(2, 2.0, 0.3, [-0.1, -0.1], [0.3, 0.1]),
    )
    ho = HorizonObstacles(obstacles, catalogue, 2, H)
    rp, _ = reference_window(ref_p, ref_v, 0, H)
    traj = run(np.array([start, 0.0, 0.0, 0.0]), ref_p, ref_v, n + 25, ctl, ho.obstacles_at(rp))
    return traj, ho


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    """A model with a learned point class ("pen") and a long mesh object class ("log") with the same reward."""
    root = tmp_path_factory.mktemp("model")
    (root / "obstacle_classes").mkdir()
    # a capsule 10 cm long along x, 2 cm thick: 8 cm segment + two 1 cm caps
    log = trimesh.creation.capsule(height=0.08, radius=0.01, count=[16, 16])
    log.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    log.export(root / "obstacle_classes" / "log.stl")
    for name, extra in [("pen", {}), ("log", {"geometry": {"type": "mesh", "file": "log.stl"}}),
                        ("log_as_point", {})]:
        doc = {"name": name, "plugin": "gaussian", "parameters": PARAMS, **extra}
        (root / "obstacle_classes" / f"{name}.yaml").write_text(yaml.safe_dump(doc))
    return root


def test_mesh_obstacle_keeps_the_learned_clearance_from_its_surface(model):
    cat = load_catalogue(model, registry=Registry())
    centre = np.array([0.1, OFFSET])

    # The response the class was taught: the clearance it keeps from a small (point) object.
    pen, _ = closed_loop([SceneObstacle("pen", centre)], cat)
    learned = np.linalg.norm(pen.p - centre, axis=1).min()
    assert 0.015 < learned < 0.04

    log, ho = closed_loop([SceneObstacle("log", centre)], cat)
    assert ho.shapes[0].kind == "mesh" and len(ho.shapes[0].faces) > 200
    _, surface = NearestPoints(ho.shapes).exact(0, embed(log.p))
    assert surface.min() > 0.7 * learned  # clear of the surface by about the learned clearance ...
    assert surface.min() < 1.3 * learned  # ... not by the object's size on top of it
    assert not ho.check(log.p[:H + 1]).collides
    np.testing.assert_allclose(log.p[-1], [0.25, 0.0], atol=0.01)  # and it still gets to the goal

    # The same reward with the paper's point feature at the object's centre cuts through the log.
    point, _ = closed_loop([SceneObstacle("log_as_point", centre)], cat)
    _, through = NearestPoints(ho.shapes).exact(0, embed(point.p))
    assert through.min() < 0.0


@pytest.mark.parametrize(("label", "low", "high"), [("cat", 0.04, 0.055), ("marker", 0.018, 0.032),
                                                    ("chair", 0.01, 0.016)])
def test_builtin_classes_keep_their_documented_clearance(label, low, high):
    """Keep far from the cat (4-5 cm), pass close to the chair (1-1.5 cm), the marker in between.

    The reference scene of the README: 15 cm in 3 s (5 cm/s mean), the object's centre 5 mm beside
    the nominal path, Q = 1000 I (1/m^2), Qv = I, Ra = 1e-3 I.
    """
    cat = load_catalogue(registry=Registry())
    centre = np.array([0.075, 0.005])
    traj, ho = closed_loop([SceneObstacle(label, centre)], cat, start=0.0, goal=0.15)
    _, surface = NearestPoints(ho.shapes).exact(0, embed(traj.p))
    assert low < surface.min() < high
    np.testing.assert_allclose(traj.p[-1], [0.15, 0.0], atol=0.01)


def test_keepout_plugin_holds_its_margin_from_a_box(tmp_path):
    (tmp_path / "obstacle_classes").mkdir()
    doc = {"name": "crate", "plugin": "keepout", "parameters": {"weight": 20000.0, "margin": 0.015},
           "geometry": {"type": "box", "size": [0.06, 0.02, 0.02]}, "feature": "radial"}
    (tmp_path / "obstacle_classes" / "crate.yaml").write_text(yaml.safe_dump(doc))
    cat = load_catalogue(tmp_path, registry=Registry())
    traj, ho = closed_loop([SceneObstacle("crate", np.array([0.1, 0.004]))], cat)
    _, surface = NearestPoints(ho.shapes).exact(0, embed(traj.p))
    # A soft barrier: the tracking term pushes the tool into the margin, never into the crate.
    assert 0.002 < surface.min() < 0.015
    np.testing.assert_allclose(traj.p[-1], [0.25, 0.0], atol=0.01)
