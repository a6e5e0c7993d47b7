"""IOC benchmark: one class from 10 demonstrations, the default fit against CMA-ES in the same run.

The demonstrations come from the project's human-like demonstrator (``wary.sim.demonstrator``)
on the planar two-wall board: a cat at 10 places along the path for training, 4 more places held
out. Both optimisers minimise the same loss (the closed-loop controller against each
demonstration, corresponding points by arc length) over the same scaled parameters; CMA-ES
(``cma``, the paper's stochastic baseline) starts from a generic guess (w = 10, 2 cm) and runs
until it reaches the default's final loss, or its evaluation or time budget runs out.
Prints one JSON object.

    python bench/ioc.py [--cma-evals 3000] [--cma-seconds 900]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np
from wary.controller.formats.demonstrations import Demonstration
from wary.controller.formats.scene import ObstacleSpec
from wary.controller.ioc.fit import fit, fit_cmaes, grid_candidates
from wary.controller.ioc.loss import loss
from wary.controller.ioc.params import ParamLayout
from wary.controller.learning.pipeline import LearnOptions, demo_problem, learn_skill, settings_for
from wary.sim.demonstrator import Demonstrator, paper_board, paper_responses

TRAIN = [(0.30, 0.010), (0.36, -0.014), (0.42, 0.006), (0.48, -0.009), (0.54, 0.015), (0.60, -0.005),
         (0.66, 0.012), (0.33, -0.007), (0.51, 0.011), (0.63, -0.013)]
HELDOUT = [(0.39, 0.009), (0.45, -0.011), (0.57, 0.007), (0.69, -0.008)]


def demos(demonstrator: Demonstrator, places, prefix: str) -> list[Demonstration]:
    out = []
    for i, (f, off) in enumerate(places):
        pos = demonstrator.place(f, off)
        t, x = demonstrator.demonstrate([("cat", pos)])
        spec = ObstacleSpec.model_validate({"class": "cat", "position": pos.tolist()})
        out.append(Demonstration(f"{prefix}{i}", t, x, (spec,)))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cma-evals", type=int, default=3000)
    ap.add_argument("--cma-seconds", type=float, default=900.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    dem = Demonstrator(paper_board(), paper_responses(), seed=11)
    nominal = [Demonstration(f"n{i}", *dem.demonstrate([])) for i in range(6)]
    train, held = demos(dem, TRAIN, "train"), demos(dem, HELDOUT, "held")
    options = LearnOptions()
    skill, _ = learn_skill(nominal, options)
    settings = settings_for(nominal + train + held, options)
    p_train = [demo_problem(d, skill, settings) for d in train]
    p_held = [demo_problem(d, skill, settings) for d in held]
    layout = ParamLayout(2, ("cat",))
    q = np.full(2, options.q)
    loss(p_train[:1], settings, layout, np.zeros(layout.size), q)  # compile outside the timing

    t0 = time.perf_counter()
    res = fit(p_train, settings, layout, q, restarts=options.restarts)
    t_default = time.perf_counter() - t0

    x0 = grid_candidates(layout, "cat", np.array([10.0]), np.array([0.02]), np.zeros(layout.size))[0]
    cma = fit_cmaes(p_train, settings, layout, q, x0, sigma0=1.0, seed=args.seed, max_evals=args.cma_evals,
                    target=res.loss, max_seconds=args.cma_seconds)
    reached = [t for t, v in cma.history if v <= res.loss]
    t_cma_same = reached[0] if reached else None
    out = {
        "bench": "ioc",
        "demonstrations": len(train),
        "parameters": layout.size,
        "default_seconds": round(t_default, 2),
        "default_loss_m2": res.loss,
        "default_rms_mm": round(1000 * res.rms, 3),
        "default_evaluations": res.evaluations,
        "cma_seconds": round(cma.seconds, 2),
        "cma_loss_m2": cma.loss,
        "cma_rms_mm": round(1000 * cma.rms, 3),
        "cma_evaluations": cma.evaluations,
        "cma_reached_default_loss": t_cma_same is not None,
        "cma_seconds_to_default_loss": None if t_cma_same is None else round(t_cma_same, 2),
        "speedup": round((t_cma_same if t_cma_same is not None else cma.seconds) / t_default, 2),
        "speedup_is_lower_bound": t_cma_same is None,
        "heldout_rms_mm_default": round(1000 * np.sqrt(loss(p_held, settings, layout, res.theta, q)), 3),
        "heldout_rms_mm_cma": round(1000 * np.sqrt(loss(p_held, settings, layout, cma.theta, q)), 3),
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version(),
                    "load_average_1min": round(os.getloadavg()[0], 2)},
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
