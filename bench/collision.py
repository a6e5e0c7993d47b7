"""Benchmark: the FCL horizon check (H = 30) against 5 primitives and against one 1000-face mesh.

Prints ONE JSON object: p50/p99 per check in ms, the budget for the primitives (<= 0.3 ms p99),
the exact FCL queries per check, the shape-aware feature build (per control step) and the machine.
Horizons slide along a 3-D path that weaves between the obstacles (some windows collide), with the
tool's shaft back to the RCM at the origin.
"""

from __future__ import annotations

import gc
import importlib.metadata
import json
import os
import platform
import time

import numpy as np
import trimesh
from wary.controller.geometry.collision import CollisionWorld, ToolModel
from wary.controller.geometry.features import NearestPoints
from wary.controller.geometry.shapes import Shape

H = 30
REPEATS = 3000


def path(n: int) -> np.ndarray:
    """A weaving 3-D tool path (n, 3) 10 cm below the RCM, m."""
    t = np.linspace(0, 1, n)
    return np.column_stack([-0.1 + 0.2 * t, 0.025 * np.sin(6 * np.pi * t), -0.1 + 0.01 * np.cos(4 * np.pi * t)])


def windows(P: np.ndarray) -> list[np.ndarray]:
    return [np.ascontiguousarray(P[k : k + H + 1]) for k in range(P.shape[0] - H)]


def timed(fn, items, repeats: int) -> tuple[np.ndarray, list]:
    """Per-call times (repeats,) in ms, cycling over items, and the results (GC paused, as in a control loop)."""
    out = []
    times = np.empty(repeats)
    gc.disable()
    try:
        for i in range(repeats):
            x = items[i % len(items)]
            t0 = time.perf_counter()
            r = fn(x)
            times[i] = time.perf_counter() - t0
            out.append(r)
    finally:
        gc.enable()
    return times * 1e3, out


def summary(ms: np.ndarray, n_items: int) -> dict:
    """p50/p99/max, plus p99 over items of each item's best run (what the code costs without scheduler preemption)."""
    reps = ms.size // n_items
    best = ms[: reps * n_items].reshape(reps, n_items).min(axis=0)
    return {"p50_ms": round(float(np.percentile(ms, 50)), 4), "p99_ms": round(float(np.percentile(ms, 99)), 4),
            "max_ms": round(float(ms.max()), 4), "p99_of_best_ms": round(float(np.percentile(best, 99)), 4)}


def main() -> None:
    primitives = [
        Shape("sphere", [-0.06, 0.03, -0.1], [0.01, 0, 0]),
        Shape("box", [-0.02, -0.03, -0.1], [0.01, 0.008, 0.02]),
        Shape("cylinder", [0.02, 0.03, -0.1], [0.006, 0.06, 0]),
        Shape("capsule", [0.06, -0.03, -0.11], [0.008, 0.02, 0]),
        Shape("box", [0.0, 0.0, -0.14], [0.05, 0.05, 0.005]),
    ]
    cyl = trimesh.creation.cylinder(radius=0.02, height=0.04, sections=250)
    mesh = Shape("mesh", [0.0, 0.015, -0.1], vertices=np.asarray(cyl.vertices), faces=np.asarray(cyl.faces))
    wins = windows(path(200))
    tool = ToolModel()
    result = {"bench": "collision", "horizon": H, "repeats": REPEATS}

    world = CollisionWorld(primitives, np.full(5, 0.003), tool, dim=3)
    for w in wins[:50]:
        world.check(w)  # warm caches
    ms, checks = timed(world.check, wins, REPEATS)
    result["primitives_5"] = {
        **summary(ms, len(wins)), "budget_p99_ms": 0.3, "within_budget": bool(np.percentile(ms, 99) <= 0.3),
        "fcl_queries_mean": round(float(np.mean([c.queries for c in checks])), 2),
        "fcl_queries_max": int(max(c.queries for c in checks)),
        "colliding_fraction": round(float(np.mean([c.collides for c in checks])), 3),
        "pairs_per_check": (H + 1) * 5 * 2,
    }

    world_m = CollisionWorld([mesh], np.array([0.003]), tool, dim=3)
    ms, checks = timed(world_m.check, wins, REPEATS)
    result["mesh_1000_faces"] = {
        **summary(ms, len(wins)), "faces": len(mesh.faces),
        "fcl_queries_mean": round(float(np.mean([c.queries for c in checks])), 2),
        "fcl_queries_max": int(max(c.queries for c in checks)),
        "colliding_fraction": round(float(np.mean([c.collides for c in checks])), 3),
    }

    # Shape-aware features per control step: closed form for primitives, budgeted FCL for the mesh.
    near = NearestPoints(primitives)
    ms, _ = timed(lambda w: [near.horizon(o, w, np.inf, 24) for o in range(5)], wins, REPEATS)
    result["features_primitives_5"] = summary(ms, len(wins))
    near_m = NearestPoints([mesh])
    ms, calls = timed(lambda w: near_m.horizon(0, w, np.inf, 24)[2], wins, REPEATS)
    result["features_mesh_1000_faces"] = {**summary(ms, len(wins)), "fcl_budget": 24, "fcl_calls_max": int(max(calls))}

    result["machine"] = {
        "platform": platform.platform(), "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(), "python": platform.python_version(), "numpy": np.__version__,
        "python_fcl": importlib.metadata.version("python-fcl"),
        "trimesh": trimesh.__version__, "load_average_1min": round(os.getloadavg()[0], 2),
        "note": "p99 includes preemption when other processes share the 2 cores; p99_of_best_ms excludes it",
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
