"""MPC: hard limits in generated scenes, the default solver against the L-BFGS reference, closed loops."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from wary.controller.mpc import closed_loop as cl
from wary.controller.mpc.ilqr_solver import ILQRSolver
from wary.controller.mpc.lbfgs import LBFGSSolver
from wary.controller.mpc.receding import RecedingHorizon, reference_window
from wary.controller.problem.limits import Limits
from wary.controller.problem.obstacle_set import ObstacleSet
from wary.controller.problem.reward import KIND_GAUSSIAN, KIND_KEEPOUT
from wary.controller.problem.weights import Weights

H, DT = 30, 0.02


def scene(seed: int, dim: int, n_obs: int):
    """A random goal switch problem: reference jumps to a new goal, obstacles near the way."""
    rng = np.random.default_rng(seed)
    lim = Limits.uniform(dim, rng.uniform(1.0, 6.0), rng.uniform(0.05, 0.3), [-0.1] * dim, [0.1] * dim)
    p0 = rng.uniform(-0.12, 0.12, dim)  # may start outside the box
    v0 = rng.uniform(-0.4, 0.4, dim)  # and faster than allowed
    goal = rng.uniform(-0.2, 0.2, dim)  # may lie outside the box
    ref_p = np.tile(goal, (H + 1, 1))
    ref_v = np.zeros((H + 1, dim))
    pos = rng.uniform(-0.1, 0.1, (n_obs, dim))
    kind = rng.choice([KIND_GAUSSIAN, KIND_KEEPOUT], n_obs)
    prec = np.stack([np.eye(dim) / 0.02**2] * n_obs) if n_obs else np.zeros((0, dim, dim))
    weights = rng.uniform(1, 100, n_obs)
    obs = ObstacleSet.static(kind, weights, prec, np.full(n_obs, 0.02), pos.reshape(n_obs, dim), H + 1)
    return lim, np.concatenate([p0, v0]), ref_p, ref_v, obs


W = {d: Weights.isotropic(d, 1e4, 10.0, 1e-3) for d in (2, 3)}


def assert_within(lim: Limits, X: np.ndarray, U: np.ndarray, s0: np.ndarray, dim: int):
    tol = 1e-9
    assert np.all(np.abs(U) <= lim.acc + tol)
    p, v = X[1:, :dim], X[1:, dim:]
    inside0 = lim.contains(s0[:dim]) and np.all(np.abs(s0[dim:]) <= lim.vel)
    if inside0:
        assert np.all(np.abs(v) <= lim.vel + tol)
        assert np.all(p >= lim.lower - tol) and np.all(p <= lim.upper + tol)
    else:
        # From an infeasible start the controller brakes back in: violations never grow.
        over_v = np.maximum(np.abs(v) - lim.vel, 0).max(axis=1)
        assert np.all(np.diff(over_v) <= tol)


@settings(max_examples=80)
@given(st.integers(0, 10**6), st.integers(2, 3), st.integers(0, 5), st.integers(1, 10))
def test_every_hard_limit_holds(seed, dim, n_obs, iters):
    lim, s0, ref_p, ref_v, obs = scene(seed, dim, n_obs)
    sol = ILQRSolver(H, DT, max_iter=iters).solve(s0, np.zeros((H, dim)), ref_p, ref_v, W[dim], lim, obs)
    assert_within(lim, sol.X, sol.U, s0, dim)


@settings(max_examples=15)
@given(st.integers(0, 10**6), st.integers(2, 3))
def test_closed_loop_stays_within_limits_and_reaches(seed, dim):
    rng = np.random.default_rng(seed)
    lim = Limits.uniform(dim, 3.0, 0.2, [-0.1] * dim, [0.1] * dim)
    goal = rng.uniform(-0.15, 0.15, dim)  # clamped to the box by the limits
    ref = np.tile(goal, (60, 1))
    tr = cl.run_static(np.zeros(2 * dim), ref, np.zeros_like(ref), 120, horizon=H, dt=DT, weights=W[dim], limits=lim,
                       kind=np.zeros(0, np.int64), weight=np.zeros(0), precision=np.zeros((0, dim, dim)),
                       margin=np.zeros(0), positions=np.zeros((0, dim)))
    assert_within(lim, tr.X, tr.U, tr.X[0], dim)
    assert np.linalg.norm(tr.p[-1] - np.clip(goal, lim.lower, lim.upper)) < 0.01


def test_default_solver_matches_reference_cost():
    """On converged solves the iLQR optimum is at least as good as L-BFGS's (same problem)."""
    worse = 0
    for seed in range(6):
        lim, s0, ref_p, ref_v, obs = scene(seed, 3, 3)
        s0 = np.concatenate([np.clip(s0[:3], -0.09, 0.09), np.zeros(3)])
        a = ILQRSolver(H, DT, max_iter=100, tol=1e-10).solve(s0, np.zeros((H, 3)), ref_p, ref_v, W[3], lim, obs)
        b = LBFGSSolver(H, DT, max_iter=500).solve(s0, np.zeros((H, 3)), ref_p, ref_v, W[3], lim, obs)
        worse += a.cost > b.cost * 1.02 + 1e-9
    assert worse == 0


def test_python_loop_equals_compiled_loop():
    dim = 2
    lim = Limits.uniform(dim, 3.0, 0.25, [-0.05, -0.05], [0.25, 0.2])
    t = np.arange(101) * DT
    s = t / t[-1]
    ref_p = np.stack([0.2 * s, 0.1 * np.sin(np.pi * s)], 1)
    ref_v = np.gradient(ref_p, DT, axis=0)
    pos = np.array([[0.1, 0.09], [0.15, 0.05]])
    prec = np.stack([np.diag([1 / 0.02**2, 1 / 0.015**2])] * 2)
    kind = np.array([KIND_GAUSSIAN, KIND_GAUSSIAN])
    w = np.array([40.0, 10.0])
    a = cl.run_static(np.zeros(4), ref_p, ref_v, 130, horizon=H, dt=DT, weights=W[dim], limits=lim, kind=kind,
                      weight=w, precision=prec, margin=np.zeros(2), positions=pos)
    obs = ObstacleSet.static(kind, w, prec, np.zeros(2), pos, H + 1)
    ctrl = RecedingHorizon(ILQRSolver(H, DT), W[dim], lim)
    b = cl.run(np.zeros(4), ref_p, ref_v, 130, ctrl, lambda k, plan: obs)
    assert np.array_equal(a.X, b.X)
    assert np.min(np.linalg.norm(a.p[:, None] - pos[None], axis=2)) > 0.02  # and it avoided them


@pytest.mark.parametrize("param", ["log_w", "log_sigma", "log_q"])
def test_closed_loop_sensitivity_matches_finite_differences(param):
    dim = 2
    lim = Limits.uniform(dim, 5.0, 0.3, [-0.1, -0.1], [0.3, 0.3])
    t = np.arange(121) * DT
    s = t / t[-1]
    sm = 10 * s**3 - 15 * s**4 + 6 * s**5
    ref_p = np.stack([0.15 * sm, 0.05 * np.sin(np.pi * sm)], 1)
    ref_v = np.gradient(ref_p, DT, axis=0)
    pos = np.array([[0.075, 0.04]])
    base = {"w": 20.0, "sigma": 0.02, "q": 1e4}

    def run(theta_shift=0.0, sens=False):
        v = dict(base)
        key = param.split("_", 1)[1]
        v[key] = v[key] * np.exp(theta_shift)
        prec = np.array([np.eye(2) / v["sigma"] ** 2])
        derivs = None
        if sens:
            dQ = np.zeros((2, 2, 1))
            dW = np.zeros((1, 1))
            dP = np.zeros((1, 2, 2, 1))
            if key == "w":
                dW[0, 0] = v["w"]
            elif key == "sigma":
                dP[0, :, :, 0] = -2 * prec[0]
            else:
                dQ[:, :, 0] = np.eye(2) * v["q"]
            derivs = (dQ, dW, dP)
        return cl.run_static(np.zeros(4), ref_p, ref_v, 140, horizon=H, dt=DT,
                             weights=Weights.isotropic(2, v["q"], 10.0, 1e-3), limits=lim, kind=np.array([0]),
                             weight=np.array([v["w"]]), precision=prec, margin=np.zeros(1), positions=pos,
                             max_iter=50, tol=1e-12, param_derivs=derivs)

    tr = run(sens=True)
    eps = 1e-5
    fd = (run(eps).X - run(-eps).X) / (2 * eps)
    assert np.abs(fd).max() > 1e-3  # the parameter matters
    assert np.abs(tr.S[:, :, 0] - fd).max() <= 0.02 * np.abs(fd).max()


def test_reference_window_holds_goal():
    ref_p = np.arange(10.0)[:, None] * np.ones((1, 2))
    ref_v = np.ones((10, 2))
    p, v = reference_window(ref_p, ref_v, 7, 5)
    assert np.allclose(p[:, 0], [7, 8, 9, 9, 9, 9]) and np.allclose(v[2:], 0)
