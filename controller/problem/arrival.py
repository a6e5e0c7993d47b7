"""Arrival: the goal is the loop's equilibrium, and how far an obstacle term keeps the tool.

**The fade.** Every obstacle term is multiplied, at each sample of the nominal, by a weight that
is 1 until the nominal's *remaining* arc length (from that sample to its end) falls to
``FADE_LENGTH`` and then falls smoothly (smoothstep) to exactly 0 at the end; past the end of the
nominal it stays 0. Once the nominal has ended, the cost is the tracking term alone, whose only
equilibrium is the goal: an obstacle's tails (a keep-far class 5 cm from the goal) can no longer
hold the tool millimetres short. Along the way, where the nominal has more than ``FADE_LENGTH`` to
go, the learned terms act in full. The fade is a function of the nominal alone (not of the tool's
state or the reward's parameters), so the closed loop that inverse optimal control fits and the one
``wary plan`` and ``wary run`` execute are the same controller, and the IOC's exact Jacobians only
scale by it. It mirrors the demonstrations: a person arrives at the goal whatever is on the way,
and the demonstrator of ``examples/`` fades its swerves out over the last 2 cm in the same way.

**The kept distance.** :func:`kept_distance` is how far a repelling Gaussian term
``w exp(-f^T P f)`` keeps the tool from its anchor against the tracking term ``e^T Q e`` when the
nominal runs through the anchor: along a unit direction ``u`` (with ``s^2 = 1 / u^T P u``,
``q = u^T Q u``) the cost ``q r^2 + w exp(-r^2 / s^2)`` has its minimum at
``r* = s sqrt(ln(w / (q s^2)))`` when ``w > q s^2``, else at 0. For the shipped planar model this
is 41-44 mm for the cat and 23-25 mm for the chair, the clearances the demonstrations kept. A goal
closer to an obstacle than this is one the obstacle's learned response would claim; the
controller still goes there (the fade) and says so up front.

**Arrival.** At the goal means within ``GOAL_TOLERANCE`` of it and slower than ``ARRIVAL_SPEED``;
at rest elsewhere for ``SETTLED_TIME`` after the nominal has ended means settled short.

Positions m, velocities m/s, times s. numpy in, numpy out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from wary.controller.base.checks import check_array

FADE_LENGTH = 0.02  # m of the nominal's remaining arc length over which obstacle terms fade out
GOAL_TOLERANCE = 0.001  # m: at the goal
ARRIVAL_SPEED = 0.002  # m/s: at rest
SETTLED_TIME = 0.3  # s at rest after the nominal has ended, short of the goal: settled there


def obstacle_fade(path: np.ndarray, length: float = FADE_LENGTH) -> np.ndarray:
    """Weight (K+1,) in [0, 1] of every obstacle term at each sample of a nominal path (K+1, d), m.

    1 while the remaining arc length is at least ``length`` (m), then ``3u^2 - 2u^3`` with
    ``u = remaining / length``, exactly 0 at the last sample. ``length`` <= 0 disables the fade
    (all ones).
    """
    path = check_array("path", path, (None, None))
    if length <= 0.0:
        return np.ones(path.shape[0])
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    remaining = np.concatenate([np.cumsum(seg[::-1])[::-1], [0.0]])
    u = np.clip(remaining / float(length), 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def fade_window(fade: np.ndarray, start: float, horizon: int) -> np.ndarray:
    """The fade at steps ``start + h``, h = 0..H (H+1,), linearly interpolated; past the end its last value.

    Parameters
    ----------
    fade: (K+1,) from :func:`obstacle_fade`, one value per nominal sample (step ``dt``).
    start: the current step index, fractional allowed (the service's progress time / dt).
    horizon: H.
    """
    x = max(0.0, float(start)) + np.arange(horizon + 1)
    return np.interp(x, np.arange(fade.shape[0]), fade)


def kept_distance(weight: np.ndarray, precision: np.ndarray, Q: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """How far (n,) m each repelling Gaussian term keeps the tool from its anchor, along ``direction``.

    Parameters
    ----------
    weight: (n,) term weights (<= 0, an attracting term, keeps nothing: 0).
    precision: (n, d, d) world-frame precisions P, 1/m^2.
    Q: (d, d) tracking weight, 1/m^2.
    direction: (n, d) from each anchor toward the point of interest (normalised here; a zero
        vector takes the term's widest axis).
    """
    w = check_array("weight", weight, (None,))
    n = w.shape[0]
    P = check_array("precision", precision, (n, None, None))
    d = P.shape[1]
    Q = check_array("Q", Q, (d, d))
    u = check_array("direction", direction, (n, d)).copy()
    out = np.zeros(n)
    for o in range(n):
        norm = float(np.linalg.norm(u[o]))
        if norm < 1e-12:
            _, vecs = np.linalg.eigh(P[o])
            u[o] = vecs[:, 0]  # the smallest precision: the widest axis
        else:
            u[o] /= norm
        s2 = 1.0 / float(u[o] @ P[o] @ u[o])
        q = float(u[o] @ Q @ u[o])
        if w[o] > q * s2:
            out[o] = float(np.sqrt(s2 * np.log(w[o] / (q * s2))))
    return out


@dataclass(frozen=True)
class ArrivalTest:
    """When a closed loop has ended: at the goal and at rest, or at rest elsewhere for ``settle`` s.

    Parameters
    ----------
    goal: (d,) m. tolerance: m from the goal. speed: m/s, at rest below it.
    after: s, the earliest time of a verdict (the nominal's duration: a tool that pauses on the
        way has not arrived). settle: s at rest short of the goal that count as settled there.
    """

    goal: np.ndarray
    tolerance: float = GOAL_TOLERANCE
    speed: float = ARRIVAL_SPEED
    after: float = 0.0
    settle: float = SETTLED_TIME
