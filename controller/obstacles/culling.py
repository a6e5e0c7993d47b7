"""Which perceived obstacles can matter to the next horizon: culling, and the K nearest along the plan.

Pure numpy (positions in task coordinates, m). Over one horizon of ``H`` steps of ``dt`` s the tool
cannot travel farther than ``|vel| H dt`` (:func:`horizon_reach`: the velocity limits bound every
plan), so an obstacle whose reach (its class's term, its geometry, its safety margin and the tool's
radius) ends farther than that from the tool's *region* cannot touch the horizon: it is culled. The
region is the tool point in a planar task; in 3-D with the shaft it is the segment from the remote
centre of motion (the base origin) to the tool, since the shaft covers everything between them (every
point of the shaft at any reachable tool position lies within the reach of that segment).

Of the obstacles left, :func:`nearest_by_clearance` ranks them by a lower bound on their clearance
along the plan (the smallest centre distance to a planned position minus the body's bounding
radius): the first ``K`` enter the solver.
"""

from __future__ import annotations

import numpy as np


def horizon_reach(vel: np.ndarray, horizon: int, dt: float) -> float:
    """The farthest the tool can travel over one horizon, m: ``|vel| H dt``.

    ``vel`` (d,) the velocity limits, m/s; ``horizon`` H steps of ``dt`` s.
    """
    return float(np.linalg.norm(np.asarray(vel, float)) * int(horizon) * float(dt))


def region_distance(points: np.ndarray, tool: np.ndarray, shaft: bool) -> np.ndarray:
    """Distance (n,) m from each of ``points`` (n, d) to the tool's region.

    ``tool`` (d,) the tool position, m. ``shaft``: the region is the segment from the origin (the
    remote centre of motion) to the tool (3-D tools); else the tool point alone.
    """
    P = np.asarray(points, float)
    t = np.asarray(tool, float)
    if not shaft:
        return np.linalg.norm(P - t, axis=1)
    length2 = float(t @ t)
    u = np.zeros(P.shape[0]) if length2 < 1e-18 else np.clip(P @ t / length2, 0.0, 1.0)
    return np.linalg.norm(P - u[:, None] * t, axis=1)


def within_reach(points: np.ndarray, radii: np.ndarray, tool: np.ndarray, reach: float, shaft: bool) -> np.ndarray:
    """(n,) bool: the obstacles whose ``radii`` (n,) m reach within ``reach`` m of the tool's region.

    An obstacle outside (False) cannot touch any tool position the horizon can reach; ``radii`` may
    be infinite (a term of unknown reach is never culled).
    """
    return region_distance(points, tool, shaft) - float(reach) <= np.asarray(radii, float)


def clearance_bounds(points: np.ndarray, body: np.ndarray, plan: np.ndarray) -> np.ndarray:
    """Lower bounds (n,) m on each obstacle's clearance from the planned tool positions.

    ``points`` (n, d) obstacle centres, ``body`` (n,) their bounding radii plus margins, m;
    ``plan`` (m, d) tool positions, m: ``min_j |points_i - plan_j| - body_i``.
    """
    P = np.asarray(points, float)
    X = np.asarray(plan, float).reshape(-1, P.shape[1] if P.ndim == 2 else 1)
    if P.shape[0] == 0:
        return np.zeros(0)
    d = np.sqrt(((P[:, None, :] - X[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
    return d - np.asarray(body, float)


def nearest_by_clearance(points: np.ndarray, body: np.ndarray, plan: np.ndarray, k: int) -> np.ndarray:
    """Indices (at most ``k``,) of the obstacles nearest the plan by :func:`clearance_bounds`, nearest first.

    Ties keep the obstacles' order (stable), so the same scene gives the same choice.
    """
    bounds = clearance_bounds(points, body, plan)
    order = np.argsort(bounds, kind="stable")
    return order[: max(0, int(k))]
