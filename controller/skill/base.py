"""What every skill model shares: ``Rollout``, the ``SkillModel`` protocol, the dispatcher.

A skill model (DMP or DS-GMR) is a spring-damper ``x'' = k (u(t) - x) - c x'`` pulled towards a
moving attractor ``u(t)`` that the model computes from the learned shape and the requested start,
goal and duration. Exposing ``attractor`` and ``gains`` lets other code (the steering baseline)
add coupling terms to any model without knowing which one it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np
from wary.controller.base.checks import check_array, check_dim
from wary.controller.base.errors import ArrayCheckError
from wary.controller.skill.integrate import integrate_linear

# Internal integration steps per rollout, at least; the attractor varies on the scale of one
# basis function (duration / 30), so 2000 steps keep the first-order-hold error far below 1e-6.
MIN_INTERNAL_STEPS = 2000


@dataclass(frozen=True)
class Rollout:
    """A sampled motion: ``t (K+1,)`` s at k*dt, ``x (K+1, d)`` m, ``v (K+1, d)`` m/s."""

    t: np.ndarray
    x: np.ndarray
    v: np.ndarray


@runtime_checkable
class SkillModel(Protocol):
    """A learned nominal skill that produces a motion for a new start, goal and duration."""

    kind: ClassVar[str]

    @property
    def dim(self) -> int:
        """Spatial dimension d (2 or 3)."""
        ...

    @property
    def duration(self) -> float:
        """Demonstrated duration, s (the natural default for a rollout)."""
        ...

    @classmethod
    def fit(cls, t: np.ndarray, x: np.ndarray, **options: Any) -> SkillModel:
        """Learn from one trajectory: ``t (n,)`` s, ``x (n, d)`` m."""
        ...

    def rollout(
        self, start: np.ndarray, goal: np.ndarray, duration: float, dt: float
    ) -> Rollout:
        """Produce the motion ``start (d,)`` -> ``goal (d,)`` (m) in ``duration`` s at ``dt`` s."""
        ...

    def attractor(
        self, start: np.ndarray, goal: np.ndarray, duration: float, t: np.ndarray
    ) -> np.ndarray:
        """Return the attractor ``u (n, d)`` (m) at ``t (n,)`` s of a ``duration``-second motion."""
        ...

    def gains(self, duration: float) -> tuple[float, float]:
        """Return the spring-damper (stiffness 1/s^2, damping 1/s) for a motion of ``duration``."""
        ...

    def to_dict(self) -> dict[str, Any]:
        """Return plain floats and lists (YAML-serialisable), with a ``"kind"`` field."""
        ...

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SkillModel:
        """Inverse of ``to_dict``."""
        ...


def output_steps(duration: float, dt: float) -> tuple[int, float]:
    """Return (K, K*dt): the number of output steps and the duration the motion is timed to.

    Parameters
    ----------
    duration: requested duration, s.  dt: output sample spacing, s.

    The motion is timed to K*dt with K = round(duration / dt), so that its last sample is its end.
    """
    if not (math.isfinite(duration) and math.isfinite(dt)) or dt <= 0.0:
        raise ArrayCheckError(
            f"duration, dt: expected finite values and dt > 0, got {duration}, {dt}"
        )
    k = round(duration / dt)
    if k < 1:
        raise ArrayCheckError(f"duration: expected at least one step of dt={dt}, got {duration}")
    return k, k * dt


def check_trajectory(t: object, x: object) -> tuple[np.ndarray, np.ndarray]:
    """Check ``t (n,)`` strictly increasing seconds and ``x (n, d)`` metres, n >= 3, d in {2, 3}."""
    t = check_array("t", t, (None,))
    x = check_array("x", x, (t.shape[0], None))
    check_dim("x", x.shape[1])
    if t.shape[0] < 3:
        raise ArrayCheckError(f"t: expected at least 3 samples, got {t.shape[0]}")
    if np.any(np.diff(t) <= 0.0):
        raise ArrayCheckError("t: expected strictly increasing times")
    return t, x


def check_endpoints(
    model: SkillModel, start: object, goal: object
) -> tuple[np.ndarray, np.ndarray]:
    """Check ``start`` and ``goal`` as (d,) arrays of the model's dimension."""
    d = model.dim
    return check_array("start", start, (d,)), check_array("goal", goal, (d,))


def track(
    model: SkillModel,
    start: object,
    goal: object,
    duration: float,
    dt: float,
    v0: object | None = None,
    *,
    end_at_rest: bool = False,
) -> Rollout:
    """Roll out ``model``'s spring-damper from ``start`` towards its attractor; see ``SkillModel``.

    Parameters
    ----------
    start, goal: (d,) m.  duration: s (timed to round(duration/dt)*dt).  dt: s.
    v0: (d,) initial velocity, m/s; default at rest.
    end_at_rest: add to the attractor the combination of two terms of the phase p (``p^3 (1-p)`` and
        ``p^3 (1-p)^2``: zero at both ends, flat at the start; the first with a slope at the end, the
        second without, so that the pair stays well conditioned however stiff the spring-damper is) that
        makes the tracked motion end exactly at ``goal`` and at rest.
        An attractor that arrives at the goal only at the end leaves the spring-damper lagging behind it
        (DS-GMR: about 1.4 mm short, still moving, on the shipped planar skill), and the controller,
        whose cost after the nominal is tracking of its last sample, would then stop that far short.
    """
    start, goal = check_endpoints(model, start, goal)
    vel0 = np.zeros(model.dim) if v0 is None else check_array("v0", v0, (model.dim,))
    k_out, total = output_steps(duration, dt)
    sub = max(1, math.ceil(MIN_INTERNAL_STEPS / k_out))
    h = dt / sub
    t_int = np.arange(k_out * sub + 1) * h
    u = model.attractor(start, goal, total, t_int)
    k, c = model.gains(total)
    x, v = integrate_linear(start, vel0, u, k, c, h)
    if end_at_rest:
        # the spring-damper is linear: the bumps' responses from rest superpose onto the motion
        p = t_int / t_int[-1]
        bumps = [p**3 * (1 - p), p**3 * (1 - p) ** 2]
        resp = [integrate_linear(np.zeros(1), np.zeros(1), b[:, None], k, c, h) for b in bumps]
        M = np.array([[r[0][-1, 0] for r in resp], [r[1][-1, 0] for r in resp]])
        a = np.linalg.solve(M, np.stack([goal - x[-1], -v[-1]]))  # (2 terms, d)
        x = x + sum(a[i][None, :] * resp[i][0] for i in range(2))
        v = v + sum(a[i][None, :] * resp[i][1] for i in range(2))
    return Rollout(t=np.arange(k_out + 1) * dt, x=x[::sub].copy(), v=v[::sub].copy())


class AttractorSkill:
    """What the DMP and DS-GMR share: a demonstrated ``start``/``goal`` (d,) m and ``demo_duration``
    s, and a rollout that tracks the model's attractor with its spring-damper (:func:`track`).

    Subclasses define ``attractor(start, goal, duration, t)`` and ``gains(duration)``.
    """

    start: np.ndarray
    demo_duration: float

    @property
    def dim(self) -> int:
        """Spatial dimension d."""
        return self.start.shape[0]

    @property
    def duration(self) -> float:
        """Demonstrated duration, s."""
        return self.demo_duration

    def rollout(
        self,
        start: np.ndarray,
        goal: np.ndarray,
        duration: float,
        dt: float,
        *,
        v0: np.ndarray | None = None,
    ) -> Rollout:
        """Track the attractor from ``start`` to ``goal``.

        Parameters
        ----------
        start, goal: (d,) m.  duration: s; the motion is timed to K*dt, K = round(duration/dt).
        dt: output sample spacing, s.  v0: (d,) initial velocity, m/s (default at rest).

        Returns a ``Rollout`` with K+1 samples.
        """
        return track(self, start, goal, duration, dt, v0)
