"""Random scenes: does ``wary plan`` reach the goal, and keep the learned clearances, on scenes it never saw?

    python bench/random_scenes.py [--scenes 300] [--seed 1] [--near-goal 0.2] [--model MODEL_DIR]

The campaign of :mod:`wary.sim.random_scenes`: the demonstrator's training demonstrations of three
classes (cat 45 mm, marker 34 mm, sponge 18 mm from the centre) are learned (or ``--model`` is
used), then every scene (goal moved up to 2 cm, 1-3 obstacles within 2 cm of the path between
25 % and 75 % of it, and in ``--near-goal`` of the scenes one more obstacle 1-6 cm from the goal)
goes through the pure planner (:func:`wary.controller.planning.plan.plan`) twice:

* **with the arrival fade** (the controller as shipped, the mechanism the model was learned with);
* **baseline: without it** (``fade_time=0``, the controller before it), same model, same scenes,
  same start, the same ``max_time`` (3 nominal durations) and the same arrival test. The baseline's
  misses are then run again for 10 nominal durations without the settling stop, to show that more
  time does not bring them in (``baseline_misses_curve``: goal error against time allowed).

Reported: outcomes; goal misses (not arrived within 1 mm) among the goals clear of every keep-out;
the distribution of goal errors and of arrival time past the nominal; each obstacle on the way
(not the one placed near the goal) by the ratio of its planned clearance to the demonstrator's in
the same scene, split into *isolated* obstacles (every other one farther than the sum of the two
classes' clearances: their responses do not interact) and *crowded* ones; how far the fade moved
the closest approach to each obstacle on the way; planning time per scene with and without the
fade. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from collections import Counter

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

PCT = (0, 1, 5, 25, 50, 75, 95, 99, 100)


def pct(values, scale: float = 1.0, digits: int = 3) -> dict:
    """Percentiles of ``values`` (times ``scale``) as {"p0": ..., "p50": ..., "p100": ...}; {} when empty."""
    v = np.asarray(values, float)
    if v.size == 0:
        return {}
    return {f"p{p}": round(float(np.percentile(v, p)) * scale, digits) for p in PCT}


def isolated(case, i: int) -> bool:
    """True when every other obstacle of ``case`` is farther from obstacle i than the two classes' clearances."""
    from wary.sim.random_scenes import RESPONSES

    mine = RESPONSES[case.classes[i]].clearance
    return all(np.linalg.norm(case.positions[i] - case.positions[j]) >= mine + RESPONSES[case.classes[j]].clearance
               for j in range(len(case.classes)) if j != i)


def evaluate(case, model, catalogue, *, fade: bool = True, **kw) -> dict:
    """Plan one case; its outcome, goal error (m), arrival time past the nominal (s), claims, clearances (m)."""
    from wary.controller.planning.plan import plan

    t0 = time.perf_counter()
    r = plan(model, case.scene(), catalogue, **({} if fade else {"fade_time": 0.0}), **kw)
    seconds = time.perf_counter() - t0
    return {"outcome": r.outcome, "goal_error": r.goal_error, "reason": r.reason,
            "late": None if r.arrival_time is None else r.arrival_time - r.duration,
            "keepout": any(c.keepout for c in r.claims), "reach": sum(not c.keepout for c in r.claims),
            "clearances": r.clearances, "seconds": seconds, "duration": r.duration}


def learn_campaign_model(out_dir) -> float:
    """Learn the campaign's model into ``out_dir``; returns the seconds it took."""
    from wary.controller.learning.pipeline import learn
    from wary.controller.model.files import write_model
    from wary.sim.random_scenes import training_demonstrations

    t0 = time.perf_counter()
    write_model(out_dir, learn(training_demonstrations()))
    return time.perf_counter() - t0


def summary(cases, runs, tol: float) -> dict:
    clear = [(c, r) for c, r in zip(cases, runs, strict=True) if not r["keepout"]]
    missed = [c for c, r in clear if r["outcome"] != "arrived" or r["goal_error"] > tol]
    misses = [c.index for c in missed]
    iso, crowd = [], []
    for c, r in clear:
        for i in range(len(c.classes) - (1 if c.near_goal else 0)):
            (iso if isolated(c, i) else crowd).append(r["clearances"][i] / c.clearances[i])
    return {
        "outcomes": dict(Counter(r["outcome"] for r in runs)),
        "goals_clear": len(clear),
        "goal_misses_where_clear": len(misses),
        "missed_scenes": misses[:40],
        "misses_without_an_obstacle_placed_near_the_goal": sum(not c.near_goal for c in missed),
        "those_misses_nearest_obstacle_to_goal_mm": pct([np.min(np.linalg.norm(c.positions - c.goal, axis=1))
                                                         for c in missed if not c.near_goal], 1000.0, 1),
        "misses_short_by_mm": pct([r["goal_error"] for c, r in clear if c.index in set(misses)], 1000.0),
        "misses_nearest_obstacle_to_goal_mm": pct([np.min(np.linalg.norm(c.positions - c.goal, axis=1))
                                                   for c in missed], 1000.0, 1),
        "goal_error_mm": pct([r["goal_error"] for _, r in clear], 1000.0),
        "arrival_after_nominal_s": pct([r["late"] for _, r in clear if r["late"] is not None]),
        "goals_within_reach_arrived": sum(r["reach"] > 0 and r["outcome"] == "arrived" for _, r in clear),
        "goals_within_reach": sum(r["reach"] > 0 for _, r in clear),
        "clearance_ratio_isolated": {"n": len(iso), **pct(iso)},
        "clearance_ratio_crowded": {"n": len(crowd), **pct(crowd)},
        "plan_ms": pct([r["seconds"] for r in runs], 1000.0, 1),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=300)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--near-goal", type=float, default=0.2, help="fraction of scenes with an obstacle near the goal")
    ap.add_argument("--model", help="a model learned from wary.sim.random_scenes.training_demonstrations()")
    args = ap.parse_args(argv)

    from wary.controller.model.files import read_model
    from wary.controller.planning.plan import catalogue_for
    from wary.controller.problem.arrival import GOAL_TOLERANCE
    from wary.sim.random_scenes import RESPONSES, random_cases

    with tempfile.TemporaryDirectory() as tmp:
        learn_s = None
        model_dir = args.model
        if model_dir is None:
            model_dir = os.path.join(tmp, "model")
            learn_s = learn_campaign_model(model_dir)
        model = read_model(model_dir)
        catalogue = catalogue_for(model_dir)
        cases = random_cases(args.scenes, seed=args.seed, near_goal=args.near_goal)
        evaluate(cases[0], model, catalogue)  # compile (numba) outside the timing
        evaluate(cases[0], model, catalogue, fade=False)
        ours, base = [], []
        for c in cases:  # interleaved, so that the machine's load falls on both alike
            ours.append(evaluate(c, model, catalogue))
            base.append(evaluate(c, model, catalogue, fade=False))
    moved, where = [], []
    for c, r, q in zip(cases, ours, base, strict=True):
        if r["keepout"]:
            continue
        for i in range(len(c.classes) - c.near_goal):
            moved.append(abs(r["clearances"][i] - q["clearances"][i]))
            where.append({"scene": c.index, "class": c.classes[i],
                          "to_goal_mm": round(1000 * float(np.linalg.norm(c.positions[i] - c.goal)), 1)})
    most = int(np.argmax(moved)) if moved else None
    curve_times = (1, 2, 3, 5, 10)
    curve = {f"{k}x": [] for k in curve_times}
    missed = [c for c, r in zip(cases, base, strict=True)
              if not r["keepout"] and (r["outcome"] != "arrived" or r["goal_error"] > GOAL_TOLERANCE)]
    for c in missed:
        for k in curve_times:
            q = evaluate(c, model, catalogue, fade=False, max_time=k * ours[c.index]["duration"], settle=float("inf"))
            curve[f"{k}x"].append(q["goal_error"])
    t_ours = np.median([r["seconds"] for r in ours])
    t_base = np.median([r["seconds"] for r in base])
    out = {
        "bench": "random_scenes",
        "scenes": len(cases),
        "seed": args.seed,
        "classes": {k: v.clearance for k, v in RESPONSES.items()},
        "obstacles": int(sum(len(c.classes) for c in cases)),
        "scenes_with_an_obstacle_near_the_goal": int(sum(c.near_goal for c in cases)),
        "learn_seconds": None if learn_s is None else round(learn_s, 1),
        "goal_tolerance_mm": 1000 * GOAL_TOLERANCE,
        "fade": summary(cases, ours, GOAL_TOLERANCE),
        "baseline_no_fade": summary(cases, base, GOAL_TOLERANCE),
        "baseline_misses_curve": {"scenes": len(missed),
                                  "goal_error_mm_by_time_allowed": {k: pct(v, 1000.0) for k, v in curve.items()}},
        "closest_approach_moved_by_fade_mm": pct(moved, 1000.0, 4),
        "closest_approach_moved_most": None if most is None else {**where[most],
                                                                  "moved_mm": round(1000 * moved[most], 4)},
        "plan_time_ratio_fade_over_baseline_p50": round(float(t_ours / t_base), 3),
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "python": platform.python_version(),
                    "load_average_1min": round(os.getloadavg()[0], 2)},
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
