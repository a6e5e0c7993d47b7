"""MPC benchmark: the default iLQR against the paper's L-BFGS reference on the problem below.

H = 30, dt = 0.02 s, 3-D, five Gaussian obstacles, hard limits on acceleration, velocity and a
workspace box, a 300-step closed loop whose goal switches every 75 steps. Both solvers run the
same closed loop (same warm-start rule, same executed clamp) in this process, one after the other.
Prints one JSON object: per-solve times (ms), the speed-up at the median, and the ratio of the
closed-loop costs (default / reference).

    python bench/mpc.py [--steps 300] [--max-iter 10]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np
from wary.controller.mpc.ilqr import stage_cost
from wary.controller.mpc.ilqr_solver import ILQRSolver
from wary.controller.mpc.lbfgs import LBFGSSolver
from wary.controller.mpc.receding import RecedingHorizon, reference_window
from wary.controller.problem.limits import Limits
from wary.controller.problem.obstacle_set import ObstacleSet
from wary.controller.problem.reward import KIND_GAUSSIAN, PARTS_VALUE
from wary.controller.problem.weights import Weights

H, DT, DIM = 30, 0.02, 3


def problem(steps: int):
    limits = Limits.uniform(DIM, 3.0, 0.2, [-0.1] * DIM, [0.1] * DIM)
    weights = Weights.isotropic(DIM, 1e4, 10.0, 1e-3)
    goals = np.array([[0.08, 0.06, -0.02], [-0.07, 0.05, 0.04], [-0.06, -0.08, -0.03], [0.07, -0.05, 0.05]])
    ref_p = np.repeat(goals, steps // len(goals) + 1, axis=0)[: steps + H + 1]
    ref_v = np.zeros_like(ref_p)
    rng = np.random.default_rng(1)
    pos = np.array([[0.0, 0.055, 0.01], [-0.065, -0.01, 0.0], [0.0, -0.065, 0.01], [0.075, 0.0, 0.01],
                    [0.0, 0.0, 0.0]]) + rng.normal(0, 0.004, (5, 3))
    prec = np.stack([np.eye(3) / 0.015**2] * 5)
    obstacles = ObstacleSet.static(np.full(5, KIND_GAUSSIAN), np.array([30.0, 20.0, 30.0, 20.0, 50.0]), prec,
                                   np.zeros(5), pos, H + 1)
    return limits, weights, ref_p, ref_v, obstacles


def closed_loop(solver, steps: int):
    limits, weights, ref_p, ref_v, obstacles = problem(steps)
    ctrl = RecedingHorizon(solver, weights, limits)
    s = np.array([0.0, 0.0, -0.05, 0.0, 0.0, 0.0])
    times, iters, cost = [], [], 0.0
    work = (np.zeros(2 * DIM), np.zeros((2 * DIM, 2 * DIM)), np.zeros((3, DIM)), np.zeros((4, DIM, DIM)))
    for k in range(steps):
        rp, rv = reference_window(ref_p, ref_v, k, H)
        t0 = time.perf_counter()
        sol = ctrl.step(s, rp, rv, obstacles)
        times.append(time.perf_counter() - t0)
        iters.append(sol.iterations)
        a = sol.U[0]
        s = sol.X[1]
        cost += float(a @ weights.Ra @ a) + stage_cost(s, 1, rp, rv, weights.Q, weights.Qv, obstacles.kind,
                                                       obstacles.weight, obstacles.precision, obstacles.margin,
                                                       obstacles.anchors, obstacles.quad_g, obstacles.quad_H,
                                                       obstacles.fade, PARTS_VALUE, *work)
    return np.array(times) * 1e3, np.array(iters), cost


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--max-iter", type=int, default=10)
    args = ap.parse_args()
    default = ILQRSolver(H, DT, max_iter=args.max_iter)
    reference = LBFGSSolver(H, DT)
    closed_loop(default, 20)  # compile (numba) and warm caches outside the timing
    closed_loop(reference, 5)
    t_def, it_def, c_def = closed_loop(default, args.steps)
    t_ref, it_ref, c_ref = closed_loop(reference, args.steps)
    out = {
        "bench": "mpc",
        "problem": {"horizon": H, "dt": DT, "dim": DIM, "obstacles": 5, "steps": args.steps, "goal_switches": 3},
        "p50_ms": round(float(np.median(t_def)), 4),
        "p99_ms": round(float(np.percentile(t_def, 99)), 4),
        "max_ms": round(float(t_def.max()), 4),
        "iterations_mean": round(float(it_def.mean()), 2),
        "iterations_max": int(it_def.max()),
        "max_iter": args.max_iter,
        "ref_p50_ms": round(float(np.median(t_ref)), 4),
        "ref_p99_ms": round(float(np.percentile(t_ref, 99)), 4),
        "ref_iterations_mean": round(float(it_ref.mean()), 2),
        "speedup_p50": round(float(np.median(t_ref) / np.median(t_def)), 2),
        "cost": round(c_def, 4),
        "ref_cost": round(c_ref, 4),
        "cost_ratio": round(c_def / c_ref, 4),
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version(),
                    "load_average_1min": round(os.getloadavg()[0], 2)},
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
