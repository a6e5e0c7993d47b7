"""No stalls, no chatter: a flat face met head-on and a tall cylinder in 3-D, in closed loop with the
compiled iLQR; the surface feature's tie-break by the path direction and the anchors' relaxation.

The chatter figure is the number of sign changes of the commanded acceleration (the first action
of each solve, per axis, |a| > 1 mm/s^2) per second while the tool is within 2 cm of its closest
approach to the object's surface.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from wary.controller.geometry.features import NearestPoints, anchors_from_nearest, tiebreak_anchors
from wary.controller.geometry.shapes import Shape, embed, nearest_on_shape
from wary.controller.mpc.closed_loop import run
from wary.controller.mpc.ilqr_solver import ILQRSolver
from wary.controller.mpc.receding import RecedingHorizon, reference_window
from wary.controller.obstacles import terms
from wary.controller.obstacles.terms import HorizonObstacles, SceneObstacle, shift_rows
from wary.controller.problem.limits import Limits
from wary.controller.problem.weights import Weights
from wary.obstacle_classes.catalogue import load_catalogue
from wary.obstacle_classes.registry import Registry

H, DT, T = 30, 0.02, 3.0
START, GOAL = np.array([-0.05, 0.0, -0.1]), np.array([0.25, 0.0, -0.1])
MAX_CHANGES_PER_S = 6.0  # measured: 2.1 to 5.8 (9.2 on the slab without the anchors' relaxation)


@pytest.fixture(scope="module")
def catalogue(tmp_path_factory):
    """A 'slab' (a box 2 x 5 x 5 cm, its 5 x 5 cm face across the path) and a 'pole' (a cylinder of
    1 cm radius, 20 cm tall), both repelling with a 2 cm Gaussian from their surface."""
    root = tmp_path_factory.mktemp("head_on")
    (root / "obstacle_classes").mkdir()
    params = {"weight": 50.0, "covariance": (0.0004 * np.eye(3)).tolist()}
    for name, geom in [("slab", {"type": "box", "size": [0.02, 0.05, 0.05]}),
                       ("pole", {"type": "cylinder", "radius": 0.01, "length": 0.2})]:
        doc = {"name": name, "plugin": "gaussian", "parameters": params, "geometry": geom, "feature": "surface"}
        (root / "obstacle_classes" / f"{name}.yaml").write_text(yaml.safe_dump(doc))
    return load_catalogue(root, registry=Registry())


def closed_loop(catalogue, label: str, offset: float, orient: bool = True):
    """The compiled closed loop along x through an object 5 mm (or ``offset`` m) beside the path's line."""
    n = round(T / DT)
    s = 0.5 - 0.5 * np.cos(np.pi * np.arange(n + 1) / n)
    ref_p = START + (GOAL - START) * s[:, None]
    ref_v = np.gradient(ref_p, DT, axis=0)
    ctl = RecedingHorizon(ILQRSolver(H, DT, 10), Weights.isotropic(3, 1e3, 1.0, 1e-3),
                          Limits.uniform(3, 3.0, 0.25, [-0.2] * 3, [0.3, 0.2, 0.2]))
    ho = HorizonObstacles([SceneObstacle(label, np.array([0.1, offset, -0.1]))], catalogue, 3, H)
    if orient:
        ho.orient(ref_p)
    rp, _ = reference_window(ref_p, ref_v, 0, H)
    traj = run(np.concatenate([START, np.zeros(3)]), ref_p, ref_v, n + 100, ctl, ho.obstacles_at(rp))
    _, phi = NearestPoints(ho.shapes).exact(0, embed(traj.p))
    return traj, phi


def sign_changes_per_second(U: np.ndarray, near: np.ndarray) -> np.ndarray:
    """(d,) sign changes of each axis of ``U`` (k, d) per second over the steps ``near`` (k,) bool."""
    out = []
    for k in range(U.shape[1]):
        u = U[near, k]
        s = np.sign(u[np.abs(u) > 1e-3])
        out.append(np.count_nonzero(s[1:] != s[:-1]))
    return np.array(out, float) / max(np.count_nonzero(near) * DT, DT)


@pytest.mark.parametrize(("label", "offset"), [("slab", 0.0), ("slab", -0.005), ("pole", 0.0), ("pole", -0.005)])
def test_head_on_objects_are_passed_round_to_the_goal_without_chatter(catalogue, label, offset):
    traj, phi = closed_loop(catalogue, label, offset)
    assert np.linalg.norm(traj.p[-1] - GOAL) < 1e-3  # reached, no stall
    assert phi.min() > 0.02  # round it, never into it
    near = phi[:traj.U.shape[0]] < phi.min() + 0.02
    rate = sign_changes_per_second(traj.U, near)
    print(f"{label} offset {1000 * offset:.0f} mm: clearance {1000 * phi.min():.1f} mm, "
          f"sign changes per second {np.round(rate, 2)}")
    assert np.all(rate <= MAX_CHANGES_PER_S)


def test_without_the_path_direction_a_flat_face_met_head_on_is_run_into(catalogue):
    """The baseline: the plain surface feature only pushes back along the path, so the tool is held
    against the face until the tracking term wins and it goes through (the FCL check would stop it)."""
    _, phi = closed_loop(catalogue, "slab", 0.0, orient=False)
    assert phi.min() < 0.0


def test_the_anchor_relaxation_removes_the_period_two_chatter(catalogue, monkeypatch):
    relaxed, phi = closed_loop(catalogue, "slab", 0.0)
    monkeypatch.setattr(terms, "ANCHOR_RELAX", 1.0)  # each build's anchors alone, as before
    raw, phi_raw = closed_loop(catalogue, "slab", 0.0)
    rate = sign_changes_per_second(relaxed.U, phi[:relaxed.U.shape[0]] < phi.min() + 0.02)
    rate_raw = sign_changes_per_second(raw.U, phi_raw[:raw.U.shape[0]] < phi_raw.min() + 0.02)
    print(f"sign changes per second: {np.round(rate_raw, 2)} without the relaxation, {np.round(rate, 2)} with it")
    assert rate_raw.max() >= 1.5 * rate.max()


def test_the_tie_break_leans_only_a_head_on_feature_and_keeps_its_length():
    shape = Shape("box", np.zeros(3), [0.01, 0.025, 0.025])
    along, side = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    P = np.array([[-0.03, 0.0, 0.0],     # head-on, on the centre line
                  [-0.03, -0.001, 0.0],  # head-on, 1 mm the other side: still the object's way round
                  [0.0, 0.05, 0.0],      # beside the object: the plain surface feature
                  [0.03, 0.0, 0.0]])     # behind it
    s, phi = nearest_on_shape(shape, P)
    a = tiebreak_anchors(P, s, phi, shape.centre, along, side)
    f = P - a
    assert np.allclose(np.linalg.norm(f, axis=1), phi)
    assert f[0, 1] > 0.0 and f[1, 1] > 0.0 and f[0, 0] < 0.0
    assert np.allclose(a[2:], anchors_from_nearest(P[2:], s[2:], phi[2:]))
    inside = np.array([[0.0, 0.0, 0.0]])
    si, phii = nearest_on_shape(shape, inside)
    assert np.allclose(tiebreak_anchors(inside, si, phii, shape.centre, along, side),
                       anchors_from_nearest(inside, si, phii))


def test_shift_rows_advances_by_fractional_steps():
    rows = np.arange(5.0)[:, None] * np.ones((1, 2))
    assert np.allclose(shift_rows(rows, 1.0)[:, 0], [1, 2, 3, 4, 4])
    assert np.allclose(shift_rows(rows, 0.25)[:, 0], [0.25, 1.25, 2.25, 3.25, 4])
    assert np.allclose(shift_rows(rows, 0.0), rows)
