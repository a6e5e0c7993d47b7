"""MPC benchmark: the default iLQR against the paper's L-BFGS reference on the problem below.

H = 30, dt = 0.02 s, 3-D, five Gaussian obstacles, hard limits on acceleration, velocity and a
workspace box, a 300-step closed loop whose goal switches every 75 steps. Both solvers run the
same closed loop (same warm-start rule, same executed clamp) in this process, one after the other.
``instrument_problem``: the default on the same problem 15 cm below the remote centre of motion, its
terms at the tip and at the instrument (``SHAFT_FLAG``): p50 / p99 / iterations of each.
Prints one JSON object: the default's per-solve times (ms) as shipped, and two curves, one point
per setting: the reference's (scipy's ``ftol`` / ``gtol`` and its iteration cap) and the default's
(its iteration cap and tolerance), each point with p50 / p99 / max per solve and the closed-loop
cost over the default's as shipped. ``fair_speedup_p50`` is the reference at its fastest setting
whose closed-loop cost is within 2 % of the default's (``ref_at_matched_cost``) over the default
as shipped; ``speedup_p50_ref_default`` is against the reference's tight default, which is not a
fair comparison and is kept only to show the difference.

    python bench/mpc.py [--steps 300] [--max-iter 10]   # about 3 min on 2 cores, more when loaded
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

# Before numpy loads: OpenBLAS's worker threads spin on the other core after each call. scipy's
# L-BFGS-B calls BLAS on vectors of 90 numbers, where the threads only cost: with them the reference
# took 90 ms a solve at the median (load 7-12), its own thread's CPU 16 ms. One thread is its best.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
from wary.controller.mpc.ilqr import STAGE_WORK, stage_cost
from wary.controller.mpc.ilqr_solver import ILQRSolver
from wary.controller.mpc.lbfgs import LBFGSSolver
from wary.controller.mpc.receding import RecedingHorizon, reference_window
from wary.controller.problem.limits import Limits
from wary.controller.problem.obstacle_set import ObstacleSet
from wary.controller.problem.reward import KIND_GAUSSIAN, PARTS_VALUE, SHAFT_FLAG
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


BELOW_RCM = np.array([0.0, 0.0, -0.15])  # m: the instrument problem's workspace centre below the RCM (the origin)


def instrument_problem(steps: int, shaft: bool):
    """:func:`problem` moved 15 cm below the remote centre of motion, where a dVRK works, its terms at the tip
    or (``shaft``) at the instrument's point nearest each obstacle (``SHAFT_FLAG``), the same numbers otherwise."""
    limits, weights, ref_p, ref_v, obstacles = problem(steps)
    limits = Limits(limits.acc, limits.vel, limits.lower + BELOW_RCM, limits.upper + BELOW_RCM)
    kind = obstacles.kind | SHAFT_FLAG if shaft else obstacles.kind
    moved = ObstacleSet(kind, obstacles.weight, obstacles.precision, obstacles.margin, obstacles.anchors + BELOW_RCM,
                        obstacles.quad_g, obstacles.quad_H)
    return limits, weights, ref_p + BELOW_RCM, ref_v, moved


def closed_loop(solver, steps: int, make=problem, offset=(0.0, 0.0, 0.0)):
    limits, weights, ref_p, ref_v, obstacles = make(steps)
    ctrl = RecedingHorizon(solver, weights, limits)
    s = np.concatenate([np.array([0.0, 0.0, -0.05]) + np.asarray(offset, float), np.zeros(3)])
    times, cpu, iters, cost = [], [], [], 0.0
    work = (np.zeros(2 * DIM), np.zeros((2 * DIM, 2 * DIM)), np.zeros((3, DIM)), np.zeros((STAGE_WORK, DIM, DIM)))
    for k in range(steps):
        rp, rv = reference_window(ref_p, ref_v, k, H)
        t0 = time.perf_counter()
        c0 = time.thread_time()
        sol = ctrl.step(s, rp, rv, obstacles)
        cpu.append(time.thread_time() - c0)
        times.append(time.perf_counter() - t0)
        iters.append(sol.iterations)
        a = sol.U[0]
        s = sol.X[1]
        cost += float(a @ weights.Ra @ a) + stage_cost(s, 1, rp, rv, weights.Q, weights.Qv, obstacles.kind,
                                                       obstacles.weight, obstacles.precision, obstacles.margin,
                                                       obstacles.anchors, obstacles.quad_g, obstacles.quad_H,
                                                       obstacles.fade, PARTS_VALUE, *work)
    return np.array(times) * 1e3, np.array(iters), cost, np.array(cpu) * 1e3


# The reference's settings, tightest (its default) first: scipy's ftol and gtol, and the iteration cap.
REF_SETTINGS = [(1e-10, 1e-9, 200)] + [(tol, tol, it) for tol in (1e-7, 1e-5, 1e-4, 1e-3) for it in (50, 30, 15)]
# The default's: its iteration cap and relative-improvement tolerance (shipped: 10, 1e-6).
DEF_SETTINGS = [(it, tol) for tol in (1e-8, 1e-6, 1e-4, 1e-3) for it in (1, 2, 3, 5, 10, 20)]
MATCH = 1.02  # "matched cost": a closed-loop cost within 2 % of the shipped default's


def point(times: np.ndarray, iters: np.ndarray, cost: float, cpu: np.ndarray, base_cost: float) -> dict:
    """One point of a curve: per-solve wall p50 / p99 / max and CPU p50 / p99 (ms), iterations, cost ratio.

    The CPU time (the thread's own) leaves out the time other processes held the core: on a loaded
    machine the wall p99 is mostly theirs, the CPU p99 the solver's own worst case.
    """
    return {"p50_ms": round(float(np.median(times)), 4), "p99_ms": round(float(np.percentile(times, 99)), 4),
            "max_ms": round(float(times.max()), 4), "cpu_p50_ms": round(float(np.median(cpu)), 4),
            "cpu_p99_ms": round(float(np.percentile(cpu, 99)), 4), "iterations_mean": round(float(iters.mean()), 2),
            "cost_ratio": round(cost / base_cost, 5)}


def fastest_matched(curve: list[dict]) -> dict:
    """The point with the lowest p50 among those whose cost ratio is within :data:`MATCH`."""
    return min((c for c in curve if c["cost_ratio"] <= MATCH), key=lambda c: c["p50_ms"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--max-iter", type=int, default=10, help="the default solver's shipped iteration cap")
    args = ap.parse_args()
    load_before = os.getloadavg()[0]
    default = ILQRSolver(H, DT, max_iter=args.max_iter)
    closed_loop(default, 20)  # compile (numba) and warm caches outside the timing
    closed_loop(LBFGSSolver(H, DT), 5)
    t_def, it_def, c_def, cpu_def = closed_loop(default, args.steps)
    ref_curve = []
    for ftol, gtol, it in REF_SETTINGS:
        t, n, c, cpu = closed_loop(LBFGSSolver(H, DT, max_iter=it, tol=ftol, gtol=gtol), args.steps)
        ref_curve.append({"ftol": ftol, "gtol": gtol, "max_iter": it, **point(t, n, c, cpu, c_def)})
    def_curve = []
    for it, tol in DEF_SETTINGS:
        t, n, c, cpu = closed_loop(ILQRSolver(H, DT, max_iter=it, tol=tol), args.steps)
        def_curve.append({"max_iter": it, "tol": tol, **point(t, n, c, cpu, c_def)})
    instrument = {}
    for name, shaft in (("tip", False), ("instrument", True)):
        def make(n, sh=shaft):
            return instrument_problem(n, sh)

        closed_loop(default, 20, make, BELOW_RCM)
        t, n, c, cpu = closed_loop(default, args.steps, make, BELOW_RCM)
        instrument[name] = {**point(t, n, c, cpu, c_def), "iterations_max": int(n.max()), "cost": round(c, 4)}
    # the shipped default once more at the end: how far the machine's load moved the timings
    t_def2 = closed_loop(default, args.steps)[0]
    ref_default = ref_curve[0]
    ref_best = fastest_matched(ref_curve)
    def_best = fastest_matched(def_curve)
    p50 = float(np.median(t_def))
    out = {
        "bench": "mpc",
        "problem": {"horizon": H, "dt": DT, "dim": DIM, "obstacles": 5, "steps": args.steps, "goal_switches": 3},
        "p50_ms": round(p50, 4),
        "p99_ms": round(float(np.percentile(t_def, 99)), 4),
        "max_ms": round(float(t_def.max()), 4),
        "cpu_p50_ms": round(float(np.median(cpu_def)), 4),
        "cpu_p99_ms": round(float(np.percentile(cpu_def, 99)), 4),
        "p50_ms_rerun_at_end": round(float(np.median(t_def2)), 4),
        "iterations_mean": round(float(it_def.mean()), 2),
        "iterations_max": int(it_def.max()),
        "max_iter": args.max_iter,
        "cost": round(c_def, 4),
        "ref_default": ref_default,
        "speedup_p50_ref_default": round(ref_default["p50_ms"] / p50, 2),
        "ref_at_matched_cost": ref_best,
        "fair_speedup_p50": round(ref_best["p50_ms"] / p50, 2),
        "fair_speedup_p99": round(ref_best["p99_ms"] / float(np.percentile(t_def, 99)), 2),
        "fair_speedup_cpu_p50": round(ref_best["cpu_p50_ms"] / float(np.median(cpu_def)), 2),
        "default_at_matched_cost": def_best,
        "fair_speedup_p50_both_at_matched_cost": round(ref_best["p50_ms"] / def_best["p50_ms"], 2),
        "match": MATCH,
        "instrument_problem": {"below_rcm_m": BELOW_RCM.tolist(), **instrument,
                               "p50_ratio_instrument_over_tip": round(instrument["instrument"]["p50_ms"]
                                                                      / instrument["tip"]["p50_ms"], 3)},
        "ref_curve": ref_curve,
        "default_curve": def_curve,
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version(),
                    "load_average_1min_start": round(load_before, 2),
                    "load_average_1min": round(os.getloadavg()[0], 2)},
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
