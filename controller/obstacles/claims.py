"""Which obstacles claim a goal: its keep-out holds it (refused), or its learned response reaches it (said).

The closed loop reaches any goal outside every obstacle's keep-out (the arrival fade of
:mod:`wary.controller.problem.arrival`). What it cannot do, and should not try silently:

* **a goal inside a keep-out**: the tool at the goal would touch an obstacle's geometry inflated
  by its class's safety margin (the FCL check the service makes of every plan: tip, and shaft in
  3-D), or lie inside a ``keepout`` term's margin. The motion would end in a protective stop
  short of it, so the goal is refused up front, with the obstacle and the depth;
* **a goal inside an obstacle's reach**: closer to a repelling class's anchor than the distance the
  class keeps (:func:`wary.controller.problem.arrival.kept_distance`, along the direction from
  the obstacle to the goal). The goal is reached, and that is said up front: the tool will end that
  close to the obstacle, closer than its class keeps elsewhere.

Classes left out of the collision check (``collision_check: false``) have no keep-out, and
attracting classes keep nothing, so neither claims a goal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from wary.controller.base.checks import check_array
from wary.controller.geometry.collision import SHAFT, TIP
from wary.controller.geometry.shapes import embed
from wary.controller.obstacles.terms import HorizonObstacles
from wary.controller.problem.arrival import kept_distance
from wary.controller.problem.reward import KIND_GAUSSIAN, KIND_KEEPOUT


@dataclass(frozen=True)
class GoalClaim:
    """One obstacle that claims the goal.

    Parameters
    ----------
    index: the obstacle's index in the :class:`HorizonObstacles`. label, cls: its label and class.
    distance: m from the term's anchor (the centre, or the nearest surface point for a surface
        feature) to the goal.
    kept: m, the distance the class keeps (0 when it keeps none).
    surface: m, signed distance from the goal to the obstacle's geometry (< 0 inside it).
    needed: m, what the collision check needs between the tool point and the geometry: the
        class's safety margin plus the tip's radius.
    keepout: why the goal is inside the keep-out: ``tip`` (the tool's tip there would touch the
        inflated geometry), ``shaft`` (a 3-D tool's shaft would), ``margin`` (inside a ``keepout``
        term's margin), or ``""`` (only the reach claims the goal).
    """

    index: int
    label: str
    cls: str
    distance: float
    kept: float
    surface: float
    needed: float
    keepout: str = ""

    def describe(self) -> str:
        """One sentence about this claim, in mm."""
        who = f"{self.label!r} (class {self.cls})" if self.label != self.cls else f"{self.label!r}"
        mm = 1000.0
        if self.keepout == "tip":
            where = (f"inside it, {-mm * self.surface:.1f} mm from its surface" if self.surface < 0
                     else f"{mm * self.surface:.1f} mm from its surface")
            return (f"the goal is inside the keep-out of {who}: {where}, where the collision check needs "
                    f"{mm * self.needed:.1f} mm (safety margin and tool tip)")
        if self.keepout == "shaft":
            return f"the tool's shaft at the goal would be inside the keep-out of {who}"
        if self.keepout == "margin":
            return f"the goal is inside the keep-out margin of {who}, {mm * self.distance:.1f} mm from it"
        return (f"the goal is {mm * self.distance:.1f} mm from {who}, which keeps {mm * self.kept:.1f} mm: "
                f"the tool will end that close to it")


def goal_claims(horizon: HorizonObstacles, goal: np.ndarray, Q: np.ndarray) -> list[GoalClaim]:
    """Every obstacle whose keep-out holds ``goal`` (d,) m or whose reach covers it, in obstacle order.

    Parameters
    ----------
    horizon: the obstacles, oriented along the nominal (:meth:`HorizonObstacles.orient`) so that
        path-frame classes have their world-frame precision.
    goal: (d,) m. Q: (d, d) the tracking weight, 1/m^2.
    """
    d = horizon.dim
    g = check_array("goal", goal, (d,))
    if horizon.count == 0:
        return []
    p3 = embed(g)
    world = horizon.world
    centres = horizon.centre_anchors()
    anchors = np.empty((horizon.count, d))
    surface = np.empty(horizon.count)
    for o in range(horizon.count):
        s, phi = horizon.nearest.exact(o, p3[None])
        surface[o] = phi[0]
        anchors[o] = centres[o] if horizon.centre_feature[o] else s[0, :d]
    offset = g[None, :] - anchors
    dist = np.linalg.norm(offset, axis=1)
    gauss = (horizon.kind == KIND_GAUSSIAN) & (horizon.weight > 0)
    kept = np.zeros(horizon.count)
    if np.any(gauss):
        kept[gauss] = kept_distance(horizon.weight[gauss], horizon.precision[gauss], Q, offset[gauss])
    out = []
    for o in range(horizon.count):
        keepout = ""
        if world.checked[o] and world.clearance(TIP, p3, o) <= 0.0:
            keepout = "tip"
        elif world.checked[o] and world.use_shaft and world.clearance(SHAFT, p3, o) <= 0.0:
            keepout = "shaft"
        elif horizon.kind[o] == KIND_KEEPOUT and dist[o] < horizon.margin[o]:
            keepout = "margin"
        if keepout or dist[o] < kept[o]:
            needed = float(world.margins[o]) + world.tool.tip_radius
            out.append(GoalClaim(o, horizon.obstacles[o].label, horizon.entries[o].name, float(dist[o]),
                                 float(kept[o]), float(surface[o]), needed, keepout))
    return out


def refusal(claims: list[GoalClaim]) -> str:
    """Why the goal is refused ("" when no claim is a keep-out): the first keep-out claim's sentence."""
    for c in claims:
        if c.keepout:
            return c.describe()
    return ""
