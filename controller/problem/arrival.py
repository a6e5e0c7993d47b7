"""Arrival: the goal is the loop's equilibrium, and how far an obstacle term keeps the tool.

**The fade.** Every obstacle term is multiplied, at each step of the nominal, by a weight that is
1 all along the nominal motion and, once the nominal has ended (at the goal), falls smoothly
(smoothstep) to exactly 0 over ``FADE_TIME``; past that it stays 0. After the fade the cost is
the tracking term alone, whose only equilibrium is the goal: an obstacle's tails (a keep-far
class 5 cm from the goal) can no longer hold the tool millimetres short. While the nominal moves,
the learned terms act in full, so the responses on the way are those the reward was learned for.
The fade is a function of the nominal's clock alone (not of the tool's state or the reward's
parameters), so the closed loop that inverse optimal control fits and the one ``wary plan`` and
``wary run`` execute are the same controller, and the IOC's exact Jacobians only scale by it
(the IOC's loops end with their demonstrations, at the nominal's end, so the fade reaches them
only through the last horizon's look-ahead past it).

**The kept distance.** :func:`kept_distance` is how far a repelling Gaussian term
``w exp(-f^T P f)`` keeps the tool from its anchor against the tracking term ``e^T Q e`` when the
nominal runs through the anchor: along a unit direction ``u`` (with ``s^2 = 1 / u^T P u``,
``q = u^T Q u``) the cost ``q r^2 + w exp(-r^2 / s^2)`` has its minimum at
``r* = s sqrt(ln(w / (q s^2)))`` when ``w > q s^2``, else at 0. For the shipped planar model this
is 41-44 mm for the cat and 23-25 mm for the chair, the clearances the demonstrations kept. A goal
closer to an obstacle than this is one the obstacle's learned response would claim; the
controller still goes there (the fade) and says so up front.

**Arrival.** At the goal means within ``GOAL_TOLERANCE`` of it and slower than ``ARRIVAL_SPEED``,
once the nominal has ended; at rest elsewhere for ``SETTLED_TIME`` once the fade is over means
settled short.

Positions m, velocities m/s, times s. numpy in, numpy out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from wary.controller.base.checks import check_array

FADE_TIME = 0.3  # s after the nominal's end over which the obstacle terms fade out
GOAL_TOLERANCE = 0.001  # m: at the goal
ARRIVAL_SPEED = 0.002  # m/s: at rest
SETTLED_TIME = 0.3  # s at rest after the fade, short of the goal: settled there


def fade_steps(dt: float, time: float = FADE_TIME) -> int:
    """The fade's length in steps of ``dt`` s (0 for ``time`` <= 0)."""
    return max(0, round(float(time) / float(dt))) if time > 0 else 0


def obstacle_fade(samples: int, dt: float, time: float = FADE_TIME) -> np.ndarray:
    """Weight (K+1+m,) in [0, 1] of every obstacle term at each step of a nominal of ``samples`` = K+1 steps.

    1 at every sample of the nominal, then ``1 - (3u^2 - 2u^3)`` for ``u = j / m`` over the
    m = ``time`` / ``dt`` steps past its end, exactly 0 at the last. ``time`` <= 0: no fade (all
    ones, K+1 values).
    """
    n = int(samples)
    if n < 1:
        raise ValueError(f"samples: expected at least 1, got {samples}")
    m = fade_steps(dt, time)
    u = np.arange(1, m + 1) / max(m, 1)
    return np.concatenate([np.ones(n), 1.0 - u * u * (3.0 - 2.0 * u)])


def fade_window(fade: np.ndarray, start: float, horizon: int) -> np.ndarray:
    """The fade at steps ``start + h``, h = 0..H (H+1,), linearly interpolated; past the end its last value.

    Parameters
    ----------
    fade: (F,) from :func:`obstacle_fade`, one value per step ``dt`` from the nominal's start.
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
    after: s, the earliest time of an arrival (the nominal's duration: a tool that pauses on the
        way has not arrived). rest_after: s, the earliest start of a rest that counts as settling
        (the end of the fade; None: ``after``). settle: s at rest short of the goal that count as
        settled there.
    """

    goal: np.ndarray
    tolerance: float = GOAL_TOLERANCE
    speed: float = ARRIVAL_SPEED
    after: float = 0.0
    settle: float = SETTLED_TIME
    rest_after: float | None = None
