"""The shaft-aware terms inside the compiled solver: an ObstacleSet kind with SHAFT_FLAG is evaluated at the
instrument's point nearest the anchor (controller/problem/shaft.py) in iLQR's stage cost, L-BFGS's gradient and
the IOC's sensitivities; a term that only the shaft feels moves the plan, a planar set is unchanged."""

from __future__ import annotations

import numpy as np
import pytest
from wary.controller.mpc import closed_loop as cl
from wary.controller.mpc.ilqr import STAGE_WORK, stage_cost
from wary.controller.mpc.ilqr_solver import ILQRSolver
from wary.controller.mpc.lbfgs import LBFGSSolver
from wary.controller.problem.limits import Limits
from wary.controller.problem.obstacle_set import ObstacleSet
from wary.controller.problem.reward import (
    KIND_GAUSSIAN,
    KIND_KEEPOUT,
    PARTS_GRADIENT,
    PARTS_HESSIANS,
    PARTS_VALUE,
    SHAFT_FLAG,
)
from wary.controller.problem.shaft import shaft_terms
from wary.controller.problem.weights import Weights

H, DT = 20, 0.02
W3 = Weights.isotropic(3, 1e4, 10.0, 1e-3)
# beside the shaft's middle, well above the tip's path at z = -0.15 (the RCM is the origin)
BESIDE_SHAFT = np.array([0.012, 0.004, -0.075])


def one(kind: int, anchor, weight: float = 20.0, sigma: float = 0.01, steps: int = H + 1) -> ObstacleSet:
    prec = np.eye(3)[None] / sigma**2 if sigma > 0 else np.zeros((1, 3, 3))  # a keep-out has no precision
    return ObstacleSet.static(np.array([kind]), np.array([weight]), prec, np.array([0.02]),
                              np.asarray(anchor, float).reshape(1, 3), steps)


def cost(s, obs: ObstacleSet, parts: int):
    ref = np.zeros((H + 1, 3))
    lx, lxx = np.zeros(6), np.zeros((6, 6))
    wv, wm = np.zeros((3, 3)), np.zeros((STAGE_WORK, 3, 3))
    c = stage_cost(s, 0, ref, ref, np.zeros((3, 3)), np.zeros((3, 3)), obs.kind, obs.weight, obs.precision,
                   obs.margin, obs.anchors, obs.quad_g, obs.quad_H, np.ones(H + 1), parts, lx, lxx, wv, wm)
    return c, lx, lxx


@pytest.mark.parametrize("kind", [KIND_GAUSSIAN, KIND_KEEPOUT])
def test_the_stage_cost_takes_the_shaft_term_with_its_exact_gradient(kind):
    rng = np.random.default_rng(4)
    for _ in range(5):
        tip = np.array([0.02, 0.0, -0.15]) + rng.normal(scale=0.01, size=3)
        s = np.concatenate([tip, np.zeros(3)])
        anchor = BESIDE_SHAFT + rng.normal(scale=0.003, size=3)
        obs = one(kind | SHAFT_FLAG, anchor, sigma=0.01 if kind == KIND_GAUSSIAN else 0.0)
        c, lx, _ = cost(s, obs, PARTS_GRADIENT)
        want, g, _, _ = shaft_terms(one(kind, anchor, sigma=0.01 if kind == KIND_GAUSSIAN else 0.0), 0, tip)
        assert c == pytest.approx(want, rel=1e-12) and c > 0
        np.testing.assert_allclose(lx[:3], g, rtol=1e-10, atol=1e-14)
        eps = 1e-7
        for j in range(3):
            dx = np.zeros(6)
            dx[j] = eps
            fd = (cost(s + dx, obs, PARTS_GRADIENT)[0] - cost(s - dx, obs, PARTS_GRADIENT)[0]) / (2 * eps)
            assert lx[j] == pytest.approx(fd, rel=1e-4, abs=1e-6)
        # the tip-only term of the same anchor, for comparison: the shaft's point is nearer the anchor
        assert c > cost(s, one(kind, anchor, sigma=0.01 if kind == KIND_GAUSSIAN else 0.0), PARTS_VALUE)[0]



def test_where_the_tip_is_nearest_the_shaft_term_is_the_tip_term():
    tip = np.array([0.02, 0.0, -0.15])
    s = np.concatenate([tip, np.zeros(3)])
    below = tip * 1.2  # beyond the tip along the shaft: the nearest point of the instrument is the tip
    a = cost(s, one(KIND_GAUSSIAN | SHAFT_FLAG, below), PARTS_HESSIANS)
    b = cost(s, one(KIND_GAUSSIAN, below), PARTS_HESSIANS)
    assert a[0] == pytest.approx(b[0], rel=1e-12)
    np.testing.assert_allclose(a[1], b[1], rtol=1e-12)
    np.testing.assert_allclose(a[2], b[2], rtol=1e-12)


def _reach(kind: int):
    lim = Limits.uniform(3, 5.0, 0.3, [-0.2, -0.2, -0.2], [0.2, 0.2, -0.05])
    t = np.arange(101) * DT
    sm = 10 * (t / t[-1]) ** 3 - 15 * (t / t[-1]) ** 4 + 6 * (t / t[-1]) ** 5
    a, b = np.array([-0.03, 0.0, -0.15]), np.array([0.07, 0.02, -0.15])
    ref_p = a + sm[:, None] * (b - a)
    ref_v = np.gradient(ref_p, DT, axis=0)
    return lim, ref_p, ref_v


def shaft_distance(P: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Distance (m) from ``point`` (3,) to the segment from the origin to each tip position of P (n, 3)."""
    t = np.clip(P @ point / np.einsum("ij,ij->i", P, P), 0.0, 1.0)
    return np.linalg.norm(t[:, None] * P - point, axis=1)


@pytest.mark.parametrize("solver", ["ilqr", "lbfgs"])
def test_a_term_only_the_shaft_feels_moves_the_plan_and_the_tip_only_one_does_not(solver):
    lim, ref_p, ref_v = _reach(KIND_GAUSSIAN)
    make = (lambda: ILQRSolver(H, DT, max_iter=30, tol=1e-9)) if solver == "ilqr" else (lambda: LBFGSSolver(H, DT))
    s0 = np.concatenate([ref_p[0], np.zeros(3)])
    out = {}
    for name, kind in (("shaft", KIND_GAUSSIAN | SHAFT_FLAG), ("tip", KIND_GAUSSIAN)):
        obs = one(kind, BESIDE_SHAFT, weight=50.0, sigma=0.012)
        sol = make().solve(s0, np.zeros((H, 3)), ref_p[30:30 + H + 1], ref_v[30:30 + H + 1], W3, lim, obs)
        out[name] = sol.X[:, :3]
    tip_only = out["tip"]
    np.testing.assert_allclose(tip_only, make().solve(s0, np.zeros((H, 3)), ref_p[30:30 + H + 1],
                                                      ref_v[30:30 + H + 1], W3, lim,
                                                      ObstacleSet.empty(H + 1, 3)).X[:, :3], atol=2e-4)
    # the shaft-aware plan keeps the shaft farther from the object than the tip-only plan does
    assert shaft_distance(out["shaft"], BESIDE_SHAFT).min() > shaft_distance(tip_only, BESIDE_SHAFT).min() + 1e-3


@pytest.mark.parametrize("param", ["w", "sigma"])
def test_the_sensitivities_go_through_the_shaft(param):
    lim, ref_p, ref_v = _reach(KIND_GAUSSIAN)
    base = {"w": 50.0, "sigma": 0.012}

    def run(shift=0.0, sens=False):
        v = dict(base)
        v[param] *= np.exp(shift)
        prec = np.eye(3)[None] / v["sigma"] ** 2
        derivs = None
        if sens:
            dQ, dW, dP = np.zeros((3, 3, 1)), np.zeros((1, 1)), np.zeros((1, 3, 3, 1))
            if param == "w":
                dW[0, 0] = v["w"]
            else:
                dP[0, :, :, 0] = -2 * prec[0]
            derivs = (dQ, dW, dP)
        return cl.run_static(np.concatenate([ref_p[0], np.zeros(3)]), ref_p, ref_v, 110, horizon=H, dt=DT,
                             weights=W3, limits=lim, kind=np.array([KIND_GAUSSIAN | SHAFT_FLAG]),
                             weight=np.array([v["w"]]), precision=prec, margin=np.zeros(1),
                             positions=BESIDE_SHAFT[None], max_iter=50, tol=1e-12, param_derivs=derivs)

    tr = run(sens=True)
    eps = 1e-5
    fd = (run(eps).X - run(-eps).X) / (2 * eps)
    assert np.abs(fd).max() > 1e-4  # the parameter matters: only the shaft feels this object
    assert np.abs(tr.S[:, :, 0] - fd).max() <= 0.03 * np.abs(fd).max()
