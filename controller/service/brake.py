"""The controlled stop: brake along the current motion at the acceleration limit, then hold.

A protective stop (a predicted contact, a tracking error, a malformed or doubtful obstacle list, a
goal claimed or rejected mid-motion, a settle timeout) does not end the ``servo_cp`` stream at
once: :class:`Brake` continues it from the last command, along the direction the last command was
moving in, decelerating until the commanded velocity is zero; then the stream ends and the arm's
own hold keeps that last point (IEC 60204-1 stop category 2, as the ros2_control fallback
controllers do). A stop where the controller no longer knows where the arm is or cannot command it
(a stale ``measured_cp``, an arm not ENABLED/homed or busy, an internal fault) still ends the
stream at once.

**The deceleration.** With ``v`` the last command's velocity (the limiter's ``v1``), ``u = v/|v|``
its direction and ``acc`` the per-axis acceleration limits, the brake decelerates along ``-u`` at
``a = min_i acc_i / |u_i|``: the largest straight-line deceleration that keeps every axis within its
limit (the axis moving fastest relative to its limit brakes at exactly its limit; for equal limits
``A`` on every axis ``a`` lies between ``A`` and ``A sqrt(d)``). The path of the stop is the
straight line ahead, so a stop never swerves.

**The steps** follow the limiter's own rule (:mod:`.limiter`): for the point meant for time ``T``,
with ``h = T - T1`` since the last one, the average velocity becomes ``max(0, |v1| - a h)`` along
``u``, so that ``|v - v1| <= a h`` per step, exactly the bound the stream's clamp enforces. The
stop distance is then at most ``|v|^2 / (2 a) + |v| h`` (:func:`stop_distance_bound`); the workspace
box still clips every point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from wary.controller.problem.limits import Limits

REST_SPEED = 1e-6  # m/s: a commanded speed below this is rest


def braking_deceleration(velocity: np.ndarray, acc: np.ndarray) -> float:
    """The straight-line braking deceleration for ``velocity`` (d,) m/s under per-axis limits ``acc`` (d,) m/s^2.

    Returns ``min_i acc_i / |u_i|`` with ``u`` the unit direction of ``velocity``, m/s^2 (``min(acc)`` at rest).
    """
    v = np.asarray(velocity, float)
    speed = float(np.linalg.norm(v))
    if speed <= REST_SPEED:
        return float(np.min(acc))
    u = np.abs(v) / speed
    moving = u > 1e-12
    return float(np.min(np.asarray(acc, float)[moving] / u[moving]))


def stop_distance_bound(speed: float, decel: float, period: float) -> float:
    """The bound on a brake's stop distance, m: ``speed^2 / (2 decel) + speed * period``.

    ``speed`` m/s, ``decel`` m/s^2 (:func:`braking_deceleration`), ``period`` s the control period.
    """
    return speed * speed / (2.0 * decel) + speed * period


@dataclass
class Brake:
    """A controlled stop in progress, in task coordinates (m, s).

    ``position`` (d,) m and ``speed`` m/s: the last command and its average speed along
    ``direction`` (d,), meant for time ``t`` s; ``decel`` m/s^2 the deceleration; ``z`` m a planar
    setpoint's height; ``orientation`` (4,) the orientation sent; ``reason`` why the stop was made;
    ``start_speed`` m/s, ``start_position`` (d,) m where it began; ``travelled`` m so far.
    """

    position: np.ndarray
    speed: float
    direction: np.ndarray
    decel: float
    t: float
    lower: np.ndarray
    upper: np.ndarray
    z: float
    orientation: np.ndarray
    reason: str
    start_speed: float
    start_position: np.ndarray
    travelled: float = 0.0
    done: bool = False
    cut_short: str = ""

    @classmethod
    def start(cls, position: np.ndarray, velocity: np.ndarray, t: float, limits: Limits, z: float,
              orientation: np.ndarray, reason: str) -> Brake:
        """A brake from the last command ``position`` (d,) m moving at ``velocity`` (d,) m/s, meant for ``t`` s."""
        p = np.array(position, float)
        v = np.array(velocity, float)
        speed = float(np.linalg.norm(v))
        direction = v / speed if speed > REST_SPEED else np.zeros_like(v)
        return cls(p, speed if speed > REST_SPEED else 0.0, direction, braking_deceleration(v, limits.acc), float(t),
                   np.asarray(limits.lower, float), np.asarray(limits.upper, float), float(z),
                   np.asarray(orientation, float), reason, speed, p.copy(), done=speed <= REST_SPEED)

    @property
    def predicted_distance(self) -> float:
        """m: the stop distance ``v^2 / (2 a)`` from the speed the brake began with (continuous braking)."""
        return self.start_speed * self.start_speed / (2.0 * self.decel)

    @property
    def stop_point(self) -> np.ndarray:
        """(d,) m: where the brake will stop (continuous braking from here), inside the workspace box."""
        ahead = self.position + self.direction * self.speed * self.speed / (2.0 * self.decel)
        return np.clip(ahead, self.lower, self.upper)

    def step(self, T: float) -> np.ndarray | None:
        """The point (d,) m meant for time ``T`` s; None once the commanded velocity is zero (the stop is done)."""
        if self.done:
            return None
        h = float(T) - self.t
        if h <= 1e-6:
            return self.position.copy()
        self.speed = max(0.0, self.speed - self.decel * h)
        if self.speed <= REST_SPEED:
            self.done = True
            return None
        nxt = np.clip(self.position + self.direction * self.speed * h, self.lower, self.upper)
        self.travelled += float(np.linalg.norm(nxt - self.position))
        self.position, self.t = nxt, float(T)
        return nxt.copy()

    def status(self) -> dict:
        """The brake for ``controller/status`` (plain JSON types)."""
        return {
            "active": not self.done and not self.cut_short,
            "reason": self.reason,
            "speed_mps": round(self.start_speed, 6),
            "decel_mps2": round(self.decel, 6),
            "stop_distance_m": round(self.predicted_distance, 6),
            "travelled_m": round(self.travelled, 6),
            "cut_short": self.cut_short,
        }
