"""Steering-angle baseline: avoidance, consistency with the plain DMP, grid tuning."""

import math

import numpy as np
import pytest
from wary.controller.base.errors import ArrayCheckError
from wary.controller.skill.dmp import DMP
from wary.controller.skill.dsgmr import DSGMR
from wary.controller.skill.steering import (
    SteeringParams,
    grid_tune,
    rollout_steering,
    steering_acceleration,
    steering_loss,
)

DURATION = 2.0


def straight(dim=2):
    t = np.linspace(0.0, DURATION, 300)
    p = t / DURATION
    s = 10 * p**3 - 15 * p**4 + 6 * p**5
    x = np.zeros((300, dim))
    x[:, 0] = 0.1 * s
    return t, x


@pytest.fixture(scope="module")
def dmp2():
    return DMP.fit(*straight(2))


def min_dist(x, o):
    return float(np.linalg.norm(x - o, axis=1).min())


@pytest.mark.parametrize("dim", [2, 3])
def test_avoids_a_point_obstacle_on_the_path(dim):
    t, x = straight(dim)
    dmp = DMP.fit(t, x)
    obs = np.zeros((1, dim))
    obs[0, 0], obs[0, 1] = 0.05, 0.001  # just off the line, so the side to pass is defined
    plain = rollout_steering(dmp, x[0], x[-1], DURATION, 0.01, obs, 0.0, 1.0)
    steered = rollout_steering(dmp, x[0], x[-1], DURATION, 0.01, obs, 1000.0, 20 / math.pi)
    assert min_dist(plain.x, obs[0]) < 0.0015
    assert min_dist(steered.x, obs[0]) > 0.008
    # it passes on the side away from the obstacle and still ends near the goal
    assert steered.x[:, 1].min() < -0.005
    assert np.linalg.norm(steered.x[-1] - x[-1]) < 2e-3


def test_without_obstacles_matches_the_plain_rollout(dmp2):
    _, x = straight(2)
    goal = x[-1] + np.array([0.0, 0.05])
    a = rollout_steering(dmp2, x[0], goal, DURATION, 0.01, np.zeros((0, 2)), 0, 1)
    b = dmp2.rollout(x[0], goal, DURATION, 0.01)
    np.testing.assert_allclose(a.x, b.x, atol=1e-7)
    np.testing.assert_allclose(a.v, b.v, atol=1e-6)


def test_works_with_dsgmr():
    t, x = straight(2)
    model = DSGMR.fit(t, x, n_components=6)
    obs = np.array([[0.05, 0.001]])
    plain = model.rollout(x[0], x[-1], DURATION, 0.01)
    r = rollout_steering(model, x[0], x[-1], DURATION, 0.01, obs, 1000.0, 20 / math.pi)
    # DS-GMR's stiffer spring resists more than the DMP's, but the obstacle still pushes it off
    assert min_dist(r.x, obs[0]) > 2 * min_dist(plain.x, obs[0]) + 0.001


def test_acceleration_formula():
    x = np.zeros((1, 2))
    v = np.array([[1.0, 0.0]])
    obs = np.array([[1.0, 1.0]])  # 45 degrees to the left of the heading
    a = steering_acceleration(x, v, obs, np.array([[2.0]]), np.array([[3.0]]), tau=0.5)
    phi = math.pi / 4
    # turned to the right (away), magnitude gamma / tau * |v| * phi * exp(-beta phi)
    np.testing.assert_allclose(a, [[0.0, -4.0 * phi * math.exp(-3.0 * phi)]], atol=1e-12)
    x3 = np.zeros((1, 3))
    v3 = np.array([[1.0, 0.0, 0.0]])
    a3 = steering_acceleration(x3, v3, np.array([[1.0, 0.0, 1.0]]), np.ones((1, 1)),
                               np.ones((1, 1)), tau=1.0)
    np.testing.assert_allclose(a3, [[0.0, 0.0, -phi * math.exp(-phi)]], atol=1e-12)
    assert np.all(steering_acceleration(x, 0 * v, obs, np.ones((1, 1)), np.ones((1, 1)), 1) == 0)


def synthetic_demos(dmp, gamma, beta, n=3, seed=0):
    rng = np.random.default_rng(seed)
    _, x = straight(2)
    demos = []
    for _ in range(n):
        o = np.array([[rng.uniform(0.03, 0.07), rng.uniform(-0.01, 0.01)]])
        r = rollout_steering(dmp, x[0], x[-1], DURATION, 0.01, o, gamma, beta)
        demos.append((r.t, r.x, o))
    return demos


@pytest.mark.slow  # 11-14 s: make test-all; test_grid_tune_separates_classes below tunes a grid in make test
def test_grid_tune_finds_the_generating_parameters(dmp2):
    demos = synthetic_demos(dmp2, 200.0, 2.0)
    classes = ["cat"] * len(demos)
    tuned = grid_tune(dmp2, demos, classes, gammas=(0, 50, 200, 1000), betas=(1, 2, 6))
    assert tuned == {"cat": SteeringParams(200.0, 2.0)}
    loss = steering_loss(dmp2, demos, classes, tuned)
    none = steering_loss(dmp2, demos, classes, {"cat": SteeringParams(0.0, 1.0)})
    assert loss < 0.5 * none


def test_grid_tune_separates_classes(dmp2):
    demos = synthetic_demos(dmp2, 500.0, 2.0, n=2, seed=1)
    demos += synthetic_demos(dmp2, 50.0, 2.0, n=2, seed=2)
    classes = ["cat", "cat", "chair", "chair"]
    tuned = grid_tune(dmp2, demos, classes, gammas=(0, 50, 500), betas=(2.0,))
    assert tuned == {"cat": SteeringParams(500.0, 2.0), "chair": SteeringParams(50.0, 2.0)}


@pytest.mark.slow  # 14-16 s: make test-all; the baseline grid-tuned on mixed scenes is tests/test_examples.py
def test_grid_tune_in_a_mixed_scene_is_coordinatewise_optimal(dmp2):
    _, x = straight(2)
    obs = np.array([[0.03, 0.002], [0.07, -0.002]])
    r = rollout_steering(dmp2, x[0], x[-1], DURATION, 0.01, obs, [500.0, 50.0], [2.0, 2.0])
    demos, classes = [(r.t, r.x, obs)], [["cat", "chair"]]
    gammas = (0.0, 50.0, 100.0, 300.0, 500.0)
    tuned = grid_tune(dmp2, demos, classes, gammas=gammas, betas=(2.0,))
    best = steering_loss(dmp2, demos, classes, tuned)
    for cls in ("cat", "chair"):
        for g in gammas:
            other = {**tuned, cls: SteeringParams(g, 2.0)}
            assert steering_loss(dmp2, demos, classes, other) >= best - 1e-12
    none = {c: SteeringParams(0.0, 2.0) for c in ("cat", "chair")}
    assert best < 0.5 * steering_loss(dmp2, demos, classes, none)


def test_tuning_input_checks(dmp2):
    demos = synthetic_demos(dmp2, 100.0, 2.0, n=1)
    with pytest.raises(ArrayCheckError):
        grid_tune(dmp2, demos, ["cat", "dog"])
    with pytest.raises(ArrayCheckError):
        grid_tune(dmp2, demos, [["cat", "dog"]])
    with pytest.raises(ArrayCheckError):
        steering_loss(dmp2, demos, ["cat"], {"dog": SteeringParams(1.0, 1.0)})
    with pytest.raises(ArrayCheckError):
        rollout_steering(dmp2, [0, 0], [1, 0], 1.0, 0.01, np.ones((1, 2)), -1.0, 1.0)
