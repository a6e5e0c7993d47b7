"""Every numba kernel of the package releases the GIL while it runs.

The service's 500 Hz loop and the Zenoh callbacks that feed it are Python threads of one process:
a kernel that kept the GIL (an MPC solve, a clearance query on the planner's thread) froze them for
its whole run. On a slow machine that was 10-12 ms ("no tick for 12 ms" in the service's log, then
a stop on a stale state or a tracking error).
"""

from __future__ import annotations

import importlib
import pkgutil
import threading
import time

import numpy as np
from numba.core.registry import CPUDispatcher
from wary.controller.mpc.ilqr_solver import ILQRSolver
from wary.controller.problem.limits import Limits
from wary.controller.problem.obstacle_set import ObstacleSet
from wary.controller.problem.weights import Weights

PACKAGES = ("wary.controller", "wary.obstacle_classes", "wary.sim")
SKIP = ("wary.controller.commands", "wary.controller.view")  # no kernels; the view needs foxglove at import


def package_kernels() -> dict[str, CPUDispatcher]:
    """Every numba dispatcher defined in a wary module, by qualified name."""
    found = {}
    infos = [i for p in PACKAGES for i in pkgutil.walk_packages(importlib.import_module(p).__path__, p + ".")]
    for info in infos:
        if info.name.startswith(SKIP) or info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == info.name:
                found[f"{info.name}.{name}"] = obj
    return found


def test_every_kernel_is_compiled_without_the_gil():
    kernels = package_kernels()
    assert "wary.controller.mpc.ilqr.ilqr_solve" in kernels and len(kernels) > 30, sorted(kernels)
    holding = sorted(name for name, k in kernels.items() if not k.targetoptions.get("nogil"))
    assert holding == [], f"these kernels keep the GIL while they run: {holding}"


def test_a_python_thread_runs_while_an_mpc_solve_is_under_way():
    H, dt = 400, 0.01
    solver = ILQRSolver(H, dt, max_iter=40, tol=0.0)
    limits = Limits.uniform(2, 3.0, 0.25, [-1.0, -1.0], [1.0, 1.0])
    weights = Weights.isotropic(2, 1e3, 1.0, 1e-3)
    ref_p = np.tile([0.2, 0.1], (H + 1, 1))
    ref_v = np.zeros((H + 1, 2))
    args = (np.zeros(4), np.zeros((H, 2)), ref_p, ref_v, weights, limits, ObstacleSet.empty(H + 1, 2))
    solver.solve(*args)  # compiled (or loaded) before the measure
    inside = threading.Event()
    done = threading.Event()
    ticks = []

    def solve():
        inside.set()
        solver.solve(*args)
        done.set()

    t0 = time.perf_counter()
    solver.solve(*args)
    solo = time.perf_counter() - t0
    worker = threading.Thread(target=solve)
    worker.start()
    inside.wait()
    while not done.is_set():  # a bytecode loop: it needs the GIL for every iteration
        ticks.append(time.perf_counter())
        time.sleep(0)
    worker.join()
    # with the GIL kept, this thread would get it back only once the solve returned: a handful of ticks
    assert solo > 0.02, f"the solve is too short ({1000 * solo:.1f} ms) to tell"
    assert len(ticks) > 200, f"{len(ticks)} ticks of this thread during a {1000 * solo:.0f} ms solve"
