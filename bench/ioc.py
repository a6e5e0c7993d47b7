"""IOC benchmark: one class from 10 demonstrations, the default fit against CMA-ES in the same run.

The demonstrations come from the project's human-like demonstrator (``wary.sim.demonstrator``): a
cat at 10 places along the path for training, 4 more places held out, on the planar two-wall board
(2-D: 4 parameters, weight and a full 2 x 2 covariance) and on ``examples/spatial``'s 3-D reach (7
parameters, a full 3 x 3 covariance, where a stochastic search has more to do). All optimisers
minimise the same loss (the closed-loop controller against each demonstration, corresponding
points by arc length) over the same scaled parameters (log weight, log Cholesky diagonal,
off-diagonals relative to their row's diagonal). CMA-ES (``cma``, the paper's stochastic
baseline) runs twice, until it reaches the default's final loss or its evaluation or time budget
runs out:

* ``cma_grid``: at its best, from the default's own grid (the same weights x widths, its time
  counted) at its best point, with a step of half the grid's spacing in those scaled parameters;
* ``cma_generic``: from a generic guess (w = 10, 2 cm) with a unit step, as before.

Prints one JSON object, one entry per dimension.

    python bench/ioc.py [--dims 2 3] [--cma-evals 3000] [--cma-seconds 900]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

# Before numpy loads: OpenBLAS's worker threads only cost on the loss's small matrices.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
from wary.controller.formats.demonstrations import Demonstration
from wary.controller.formats.scene import ObstacleSpec
from wary.controller.ioc.fit import GRID_WEIGHTS, GRID_WIDTHS, fit, fit_cmaes, grid_candidates
from wary.controller.ioc.loss import loss
from wary.controller.ioc.params import ParamLayout
from wary.controller.learning.pipeline import LearnOptions, demo_problem, learn_skill, settings_for
from wary.sim.demonstrator import Demonstrator, paper_board, paper_responses, spatial_board, spatial_responses

# (fraction of the path, offset across it: m in 2-D, (left, up) m in 3-D)
PLACES = {
    2: ([(0.30, 0.010), (0.36, -0.014), (0.42, 0.006), (0.48, -0.009), (0.54, 0.015), (0.60, -0.005),
         (0.66, 0.012), (0.33, -0.007), (0.51, 0.011), (0.63, -0.013)],
        [(0.39, 0.009), (0.45, -0.011), (0.57, 0.007), (0.69, -0.008)]),
    3: ([(0.30, (0.006, -0.008)), (0.36, (-0.004, -0.006)), (0.42, (0.008, -0.010)), (0.48, (-0.003, -0.012)),
         (0.54, (-0.009, -0.004)), (0.60, (0.002, -0.010)), (0.66, (0.007, -0.005)), (0.33, (-0.006, -0.009)),
         (0.51, (0.004, -0.006)), (0.63, (-0.008, -0.007))],
        [(0.39, (0.005, -0.007)), (0.45, (-0.006, -0.008)), (0.57, (0.003, -0.011)), (0.69, (-0.004, -0.006))]),
}


def demonstrator(dim: int) -> Demonstrator:
    if dim == 2:
        return Demonstrator(paper_board(), paper_responses(), seed=11)
    return Demonstrator(spatial_board(), spatial_responses(), duration=3.5, seed=11)


def demos(dem: Demonstrator, places, prefix: str) -> list[Demonstration]:
    out = []
    for i, (f, off) in enumerate(places):
        pos = dem.place(f, off)
        t, x = dem.demonstrate([("cat", pos)])
        spec = ObstacleSpec.model_validate({"class": "cat", "position": pos.tolist()})
        out.append(Demonstration(f"{prefix}{i}", t, x, (spec,)))
    return out


def cma_entry(res, t_before: float, target: float, held_rms_mm: float) -> dict:
    """A CMA-ES run's figures; ``t_before`` s spent before it started (the grid) is counted in."""
    def first(factor: float) -> float | None:
        times = [t for t, v in res.history if v <= factor * target]
        return round(t_before + times[0], 2) if times else None

    return {"seconds": round(t_before + res.seconds, 2), "loss_m2": res.loss, "rms_mm": round(1000 * res.rms, 3),
            "loss_over_default": round(res.loss / target, 5), "evaluations": res.evaluations,
            "reached_default_loss": first(1.0) is not None, "seconds_to_default_loss": first(1.0),
            # the default's LM ends on the local minimum itself; a stochastic search nears it slowly
            "seconds_to_within_1pct": first(1.01), "seconds_to_within_5pct": first(1.05),
            "heldout_rms_mm": held_rms_mm}


def bench_dim(dim: int, args) -> dict:
    dem = demonstrator(dim)
    nominal = [Demonstration(f"n{i}", *dem.demonstrate([])) for i in range(6)]
    train, held = demos(dem, PLACES[dim][0], "train"), demos(dem, PLACES[dim][1], "held")
    options = LearnOptions()
    skill, _ = learn_skill(nominal, options)
    settings = settings_for(nominal + train + held, options)
    p_train = [demo_problem(d, skill, settings) for d in train]
    p_held = [demo_problem(d, skill, settings) for d in held]
    layout = ParamLayout(dim, ("cat",))
    q = np.full(dim, options.q)
    loss(p_train[:1], settings, layout, np.zeros(layout.size), q)  # compile outside the timing

    def held_rms(theta) -> float:
        return round(1000 * float(np.sqrt(loss(p_held, settings, layout, theta, q))), 3)

    t0 = time.perf_counter()
    res = fit(p_train, settings, layout, q, restarts=options.restarts)
    t_default = time.perf_counter() - t0

    # CMA-ES at its best: the default's grid, then CMA-ES from its best point
    t0 = time.perf_counter()
    cands = grid_candidates(layout, "cat", GRID_WEIGHTS, GRID_WIDTHS, np.zeros(layout.size))
    scored = [(loss(p_train, settings, layout, th, q), i) for i, th in enumerate(cands)]
    t_grid = time.perf_counter() - t0
    best_val, best_i = min(scored)
    # half the grid's spacing in the scaled parameters (log weight, log width)
    step = 0.5 * min(np.log(GRID_WEIGHTS[1] / GRID_WEIGHTS[0]), np.log(GRID_WIDTHS[1] / GRID_WIDTHS[0]))
    if best_val <= res.loss:  # the grid alone already matches the default (not seen so far)
        cma_grid = {"seconds": round(t_grid, 2), "loss_m2": best_val, "reached_default_loss": True,
                    "seconds_to_default_loss": round(t_grid, 2), "seconds_to_within_1pct": round(t_grid, 2),
                    "evaluations": 0}
    else:
        r = fit_cmaes(p_train, settings, layout, q, cands[best_i], sigma0=float(step), seed=args.seed,
                      max_evals=args.cma_evals, target=res.loss, max_seconds=args.cma_seconds)
        cma_grid = cma_entry(r, t_grid, res.loss, held_rms(r.theta))
        cma_grid["evaluations"] += len(cands)
    cma_grid.update({"start": "the default's grid's best point", "sigma0": round(float(step), 3),
                     "grid_seconds": round(t_grid, 2), "grid_evaluations": len(cands)})

    x0 = grid_candidates(layout, "cat", np.array([10.0]), np.array([0.02]), np.zeros(layout.size))[0]
    r = fit_cmaes(p_train, settings, layout, q, x0, sigma0=1.0, seed=args.seed, max_evals=args.cma_evals,
                  target=res.loss, max_seconds=args.cma_seconds)
    cma_generic = cma_entry(r, 0.0, res.loss, held_rms(r.theta))
    cma_generic.update({"start": "w = 10, 2 cm", "sigma0": 1.0})

    def speedup(entry: dict, key: str = "seconds_to_default_loss") -> float:
        """CMA-ES's time to the loss over the default's (a lower bound, its whole run, if never reached)."""
        t = entry[key] if entry.get(key) is not None else entry["seconds"]
        return round(t / t_default, 2)

    return {
        "demonstrations": len(train),
        "parameters": layout.size,
        "default_seconds": round(t_default, 2),
        "default_loss_m2": res.loss,
        "default_rms_mm": round(1000 * res.rms, 3),
        "default_evaluations": res.evaluations,
        "heldout_rms_mm_default": held_rms(res.theta),
        "cma_grid": cma_grid,
        "speedup_vs_cma_grid": speedup(cma_grid),
        "speedup_vs_cma_grid_is_lower_bound": not cma_grid["reached_default_loss"],
        "speedup_vs_cma_grid_within_1pct": speedup(cma_grid, "seconds_to_within_1pct"),
        "cma_generic": cma_generic,
        "speedup_vs_cma_generic": speedup(cma_generic),
        "speedup_vs_cma_generic_is_lower_bound": not cma_generic["reached_default_loss"],
        "speedup_vs_cma_generic_within_1pct": speedup(cma_generic, "seconds_to_within_1pct"),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dims", type=int, nargs="+", default=[2, 3], choices=[2, 3])
    ap.add_argument("--cma-evals", type=int, default=3000)
    ap.add_argument("--cma-seconds", type=float, default=900.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    load_start = os.getloadavg()[0]
    out = {"bench": "ioc", **{f"{d}d": bench_dim(d, args) for d in args.dims},
           "cma_budget": {"evaluations": args.cma_evals, "seconds": args.cma_seconds},
           "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version(),
                       "load_average_1min_start": round(load_start, 2),
                       "load_average_1min": round(os.getloadavg()[0], 2)}}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
