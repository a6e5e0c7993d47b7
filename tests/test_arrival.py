"""The arrival fade and the kept distance (problem/arrival.py), and what they do to the closed loop and the IOC."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar
from wary.controller.mpc import closed_loop as cl
from wary.controller.mpc.ilqr_solver import ILQRSolver
from wary.controller.mpc.lbfgs import LBFGSSolver
from wary.controller.problem.arrival import FADE_TIME, ArrivalTest, fade_window, kept_distance, obstacle_fade
from wary.controller.problem.limits import Limits
from wary.controller.problem.obstacle_set import ObstacleSet
from wary.controller.problem.reward import KIND_GAUSSIAN
from wary.controller.problem.weights import Weights

H, DT = 30, 0.02
W = Weights.isotropic(2, 1e4, 10.0, 1e-3)
LIM = Limits.uniform(2, 3.0, 0.25, [-0.05, -0.1], [0.25, 0.2])


def nominal(n: int = 151, length: float = 0.2):
    s = np.arange(n) / (n - 1)
    sm = 10 * s**3 - 15 * s**4 + 6 * s**5
    p = np.stack([length * sm, 0.02 * np.sin(np.pi * sm)], 1)
    return p, np.gradient(p, DT, axis=0)


def test_the_fade_is_one_along_the_nominal_and_zero_after_it():
    f = obstacle_fade(151, DT)
    m = round(FADE_TIME / DT)
    assert f.shape == (151 + m,) and np.all(f[:151] == 1.0) and f[-1] == 0.0
    assert np.all(np.diff(f) <= 0) and np.all((f[151:-1] > 0) & (f[151:-1] < 1))
    assert np.all(obstacle_fade(151, DT, 0.0) == 1.0) and obstacle_fade(151, DT, 0.0).shape == (151,)  # disabled
    # past the fade the window stays at 0; fractional steps interpolate
    w = fade_window(f, len(f) - 3, 5)
    assert w.shape == (6,) and np.all(w[2:] == 0.0)
    assert fade_window(f, 151.5, 0)[0] == pytest.approx(0.5 * (f[151] + f[152]))
    with pytest.raises(ValueError, match="samples"):
        obstacle_fade(0, DT)


@given(st.floats(5.0, 500.0), st.floats(0.005, 0.04), st.floats(1e3, 1e5), st.floats(0.3, 3.0))
def test_kept_distance_is_the_minimum_of_the_tracking_against_the_term(w, sigma, q, aspect):
    P = np.diag([1 / sigma**2, 1 / (aspect * sigma) ** 2])
    u = np.array([np.cos(0.4), np.sin(0.4)])
    r = kept_distance(np.array([w]), P[None], q * np.eye(2), u[None])[0]
    s2 = 1.0 / (u @ P @ u)

    def cost(x):
        return q * x * x + w * np.exp(-x * x / s2)

    best = minimize_scalar(cost, bounds=(0.0, 10 * np.sqrt(s2)), method="bounded", options={"xatol": 1e-9}).x
    assert r == pytest.approx(best, abs=1e-5 + 1e-3 * best)
    assert kept_distance(np.array([-w]), P[None], q * np.eye(2), u[None])[0] == 0.0  # attracting: keeps nothing


def test_a_keep_far_term_near_the_goal_holds_the_loop_short_only_without_the_fade():
    ref_p, ref_v = nominal()
    goal = ref_p[-1]
    pos = goal + np.array([0.0, 0.05])  # 5 cm from the goal, off the path
    args = dict(horizon=H, dt=DT, weights=W, limits=LIM, kind=np.array([KIND_GAUSSIAN]), weight=np.array([100.0]),
                precision=np.eye(2)[None] / 0.025**2, margin=np.zeros(1), positions=pos[None])
    end = (len(ref_p) - 1) * DT
    until = ArrivalTest(goal, after=end, rest_after=end + FADE_TIME)
    with_fade = cl.run_static(np.zeros(4), ref_p, ref_v, 450, **args, until=until)
    without = cl.run_static(np.zeros(4), ref_p, ref_v, 450, **args, fade=np.ones(len(ref_p)), until=until)
    assert with_fade.outcome == "arrived" and np.linalg.norm(with_fade.p[-1] - goal) <= until.tolerance
    assert without.outcome == "settled" and np.linalg.norm(without.p[-1] - goal) > 0.002
    assert with_fade.t[-1] < end + FADE_TIME + 0.5  # arrives soon after the fade
    # on the way, until the horizon first looks past the nominal's end, the two loops are the same
    same = len(ref_p) - 1 - H
    assert np.array_equal(with_fade.X[:same], without.X[:same])
    # the general loop stops at the same state as the compiled one
    from wary.controller.mpc.receding import RecedingHorizon

    obs = ObstacleSet.static(args["kind"], args["weight"], args["precision"], args["margin"], pos[None], H + 1)
    general = cl.run(np.zeros(4), ref_p, ref_v, 450, RecedingHorizon(ILQRSolver(H, DT), W, LIM),
                     lambda k, plan: obs, until=until)
    assert general.outcome == "arrived" and np.array_equal(general.X, with_fade.X)


def test_every_solver_weights_the_terms_by_the_fade():
    rng = np.random.default_rng(2)
    ref_p = np.tile([0.1, 0.05], (H + 1, 1))
    ref_v = np.zeros((H + 1, 2))
    obs = ObstacleSet.static(np.array([KIND_GAUSSIAN]), np.array([50.0]), np.eye(2)[None] / 0.02**2, np.zeros(1),
                             np.array([[0.1, 0.06]]), H + 1)
    empty = ObstacleSet.empty(H + 1, 2)
    s0 = np.array([0.08, 0.03, 0.0, 0.0])
    for solver in (ILQRSolver(H, DT, max_iter=50, tol=1e-12), LBFGSSolver(H, DT)):
        off = solver.solve(s0, np.zeros((H, 2)), ref_p, ref_v, W, LIM, obs.faded(np.zeros(H + 1)))
        bare = solver.solve(s0, np.zeros((H, 2)), ref_p, ref_v, W, LIM, empty)
        assert np.allclose(off.X, bare.X, atol=1e-9) and off.cost == pytest.approx(bare.cost)
        full = solver.solve(s0, np.zeros((H, 2)), ref_p, ref_v, W, LIM, obs)
        half = solver.solve(s0, np.zeros((H, 2)), ref_p, ref_v, W, LIM, obs.faded(np.full(H + 1, 0.5)))
        # half the weight: the plan ends between the bare one and the full one
        dist = [np.linalg.norm(x.X[-1, :2] - [0.1, 0.06]) for x in (bare, half, full)]
        assert dist[0] < dist[1] < dist[2]
    with pytest.raises(ValueError, match="fade"):
        obs.faded(rng.uniform(size=H))


def test_the_sensitivities_hold_with_the_fade():
    ref_p, ref_v = nominal(121, 0.15)
    pos = np.array([[0.14, 0.03]])  # near the end: the loop is still near it while its term fades

    def run(log_w, sens=False):
        derivs = (np.zeros((2, 2, 1)), np.array([[np.exp(log_w)]]), np.zeros((1, 2, 2, 1))) if sens else None
        return cl.run_static(np.zeros(4), ref_p, ref_v, 150, horizon=H, dt=DT, weights=W, limits=LIM,
                             kind=np.array([KIND_GAUSSIAN]), weight=np.array([np.exp(log_w)]),
                             precision=np.eye(2)[None] / 0.02**2, margin=np.zeros(1), positions=pos, max_iter=50,
                             tol=1e-12, param_derivs=derivs)

    base = np.log(30.0)
    tr = run(base, sens=True)
    eps = 1e-5
    fd = (run(base + eps).X - run(base - eps).X) / (2 * eps)
    assert np.abs(fd).max() > 1e-3
    assert np.abs(tr.S[:, :, 0] - fd).max() <= 0.02 * np.abs(fd).max()


def test_the_ioc_fits_the_loop_with_the_fade(planar_model_dir):
    """IOC's simulated loop is exactly the planner's: the same fade, the same trajectory."""
    from wary.controller.formats.demonstrations import load_demo_dir
    from wary.controller.ioc.loss import simulate
    from wary.controller.ioc.params import ParamLayout
    from wary.controller.learning.pipeline import demo_problem
    from wary.controller.model.files import read_model

    from tests.support.paths import EXAMPLES

    model = read_model(planar_model_dir)
    demo = next(d for d in load_demo_dir(EXAMPLES / "demos") if d.classes == {"cat"})
    problem = demo_problem(demo, model.skill, model.settings)
    layout = ParamLayout(2, ("cat",))
    theta = layout.pack({"cat": model.classes["cat"]})
    tr = simulate(problem, model.settings, layout, theta, model.q)
    s = model.settings
    prec = model.classes["cat"].precision
    E = problem.frames[0]
    common = dict(horizon=s.horizon, dt=s.dt, weights=s.weights(model.q), limits=s.limits,
                  kind=np.array([KIND_GAUSSIAN]), weight=np.array([model.classes["cat"].weight]),
                  precision=(E @ prec @ E.T)[None], margin=np.zeros(1), positions=problem.positions,
                  max_iter=s.max_iter, tol=s.tol)
    faded = cl.run_static(problem.s0, problem.ref_p, problem.ref_v, problem.n_steps, **common,
                          fade=obstacle_fade(len(problem.ref_p), s.dt))
    assert np.array_equal(tr.X, faded.X)
    unfaded = cl.run_static(problem.s0, problem.ref_p, problem.ref_v, problem.n_steps, **common,
                            fade=np.ones(len(problem.ref_p)))
    assert not np.array_equal(tr.X, unfaded.X)
