"""The shaft-aware obstacle term (controller/problem/shaft.py): the shaft's point nearest the anchor,
exact gradients through the tip (finite differences), the tip's term where the anchor is beyond it."""

from __future__ import annotations

import numpy as np
import pytest
from wary.controller.problem.obstacle_set import ObstacleSet
from wary.controller.problem.reward import KIND_GAUSSIAN, KIND_KEEPOUT, PARTS_VALUE
from wary.controller.problem.shaft import shaft_point, shaft_terms


def obstacle_set(kind: int, anchor, weight: float = 5.0, cov=(0.0004, 0.0009, 0.0016)) -> ObstacleSet:
    prec = np.linalg.inv(np.diag(cov))[None]
    return ObstacleSet(np.array([kind]), np.array([weight]), prec, np.array([0.02]),
                       np.asarray(anchor, float).reshape(1, 1, 3), np.zeros((1, 1, 3)), np.zeros((1, 1, 3, 3)))


def test_the_nearest_shaft_point_and_its_jacobian():
    x = np.array([0.02, -0.01, -0.15])
    q, J = np.zeros(3), np.zeros((3, 3))
    a = np.array([0.03, 0.0, -0.06])  # beside the shaft, above the tip
    t = shaft_point(x, a, q, J)
    assert 0.0 < t < 1.0 and np.isclose((a - q) @ x, 0.0)  # the foot of the perpendicular
    eps = 1e-7
    for j in range(3):
        dx = np.zeros(3)
        dx[j] = eps
        qp, qm = np.zeros(3), np.zeros(3)
        shaft_point(x + dx, a, qp, np.zeros((3, 3)))
        shaft_point(x - dx, a, qm, np.zeros((3, 3)))
        assert np.allclose((qp - qm) / (2 * eps), J[:, j], atol=1e-6)
    assert shaft_point(x, 2.0 * x, q, J) == 1.0 and np.allclose(q, x) and np.allclose(J, np.eye(3))
    assert shaft_point(x, -x, q, J) == 0.0 and np.allclose(q, 0.0) and np.allclose(J, 0.0)


@pytest.mark.parametrize("kind", [KIND_GAUSSIAN, KIND_KEEPOUT])
@pytest.mark.parametrize("seed", range(5))
def test_the_gradient_through_the_tip_is_exact(kind, seed):
    rng = np.random.default_rng(seed)
    x = np.array([0.0, 0.0, -0.15]) + rng.uniform(-0.04, 0.04, 3)
    a = x * rng.uniform(0.3, 0.8) + rng.uniform(-0.01, 0.01, 3)  # beside the shaft
    obs = obstacle_set(kind, a)
    _, g, _, _ = shaft_terms(obs, 0, x)
    eps = 1e-7
    fd = np.array([(shaft_terms(obs, 0, x + e, PARTS_VALUE)[0] - shaft_terms(obs, 0, x - e, PARTS_VALUE)[0]) / (2 * eps)
                   for e in np.eye(3) * eps])
    assert np.allclose(g, fd, rtol=1e-5, atol=1e-6 * max(1.0, np.abs(fd).max()))


def test_beyond_the_tip_the_shaft_term_is_the_tip_term():
    x = np.array([0.01, 0.0, -0.12])
    a = x + np.array([0.005, 0.0, -0.01])  # below the tip: the tip is the nearest point
    obs = obstacle_set(KIND_GAUSSIAN, a)
    val, g, _, Hp = shaft_terms(obs, 0, x)
    f = x - a
    P = obs.precision[0]
    e = 5.0 * np.exp(-f @ P @ f)
    assert val == pytest.approx(e) and np.allclose(g, -2 * e * P @ f)
    assert np.all(np.linalg.eigvalsh(0.5 * (Hp + Hp.T)) >= -1e-9)


def test_a_tall_object_beside_the_shaft_is_felt_where_the_tip_term_is_not():
    x = np.array([0.0, 0.0, -0.15])
    a = np.array([0.008, 0.0, -0.07])  # 8 mm from the shaft's axis, 8 cm above the tip
    obs = obstacle_set(KIND_GAUSSIAN, a, cov=(0.0001, 0.0001, 0.0001))  # 1 cm wide
    val, g, _, _ = shaft_terms(obs, 0, x)
    f_tip = x - a
    tip = 5.0 * np.exp(-f_tip @ obs.precision[0] @ f_tip)
    assert tip < 1e-6 < val  # the tip's term does not see it, the shaft's does
    assert g[0] > 0.0  # the cost falls as the tip moves to -x, taking the shaft away from it


def test_a_planar_obstacle_set_has_no_shaft():
    prec = np.eye(2)[None]
    obs = ObstacleSet(np.array([KIND_GAUSSIAN]), np.array([1.0]), prec, np.zeros(1), np.zeros((1, 1, 2)),
                      np.zeros((1, 1, 2)), np.zeros((1, 1, 2, 2)))
    with pytest.raises(ValueError, match="planar"):
        shaft_terms(obs, 0, np.zeros(3))
