"""The last clamp of every setpoint: velocity, acceleration and workspace limits, per axis.

The MPC's plan already respects the hard limits, but each tick re-plans from a new estimate, so
two consecutive setpoints come from two plans. :class:`SetpointLimiter` makes the *sequence
sent* respect the limits: with ``c1``, ``c0`` the last two commands and ``T1``, ``T0`` the times
they are meant for, a new point ``p`` for time ``T`` gets the average velocity
``v = (p - c1) / (T - T1)`` clamped to ``|v| <= vel`` and ``|v - v1| <= acc (T - T1)``
(``v1`` the previous average velocity), then the workspace box. Times are the plan times the
points belong to (not send times), so that send-time jitter is not mistaken for acceleration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from wary.controller.problem.limits import Limits

CLAMP_REPORT = 1e-6  # m: a correction larger than this counts as a clamp


@dataclass
class ClampResult:
    """A clamped setpoint (d,) m and whether the clamp changed it."""

    position: np.ndarray
    clamped: bool


class SetpointLimiter:
    """Clamps a stream of setpoints (task coordinates) to ``limits``.

    Parameters
    ----------
    limits: the model's hard limits (vel m/s, acc m/s^2, workspace box m), per axis.
    """

    def __init__(self, limits: Limits):
        self.limits = limits
        self.c1: np.ndarray | None = None
        self.T1 = 0.0
        self.v1 = np.zeros(limits.dim)
        self.clamps = 0

    def reset(self, position: np.ndarray, t: float, velocity: np.ndarray | None = None) -> None:
        """Start a stream at ``position`` (d,) m at time ``t`` s, moving at ``velocity`` (default rest)."""
        self.c1 = np.array(position, float)
        self.T1 = float(t)
        self.v1 = np.zeros(self.limits.dim) if velocity is None else np.array(velocity, float)

    def clamp(self, p: np.ndarray, T: float) -> ClampResult:
        """Clamp the setpoint ``p`` (d,) m meant for time ``T`` s; it becomes the new last command."""
        lim = self.limits
        p = np.asarray(p, float)
        if self.c1 is None:
            self.reset(p, T)
        h = float(T) - self.T1
        if h <= 1e-6:  # same instant: nothing may move
            out = self.c1.copy()
        else:
            v = (p - self.c1) / h
            lo = np.maximum(-lim.vel, self.v1 - lim.acc * h)
            hi = np.minimum(lim.vel, self.v1 + lim.acc * h)
            # already above the velocity limit (only after a reset with a fast velocity): the velocity limit wins
            lo = np.minimum(lo, hi)
            v = np.clip(v, lo, hi)
            out = np.clip(self.c1 + v * h, lim.lower, lim.upper)
            self.v1 = (out - self.c1) / h
            self.T1 = float(T)
        clamped = bool(np.max(np.abs(out - p)) > CLAMP_REPORT)
        self.clamps += clamped
        self.c1 = out
        return ClampResult(out.copy(), clamped)


def step_toward(current: float, target: float, max_step: float) -> float:
    """Move ``current`` toward ``target`` by at most ``max_step`` (a scalar rate limit)."""
    return current + float(np.clip(target - current, -max_step, max_step))
