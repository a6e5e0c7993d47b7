"""Discrete dynamic movement primitive with a similarity goal-change correction.

Transformation system (Ijspeert et al. 2013, Pastor et al. 2009), for a motion of duration tau:

    tau^2 x'' = alpha (beta (g - x) - tau x') + S f(s),    tau s' = -alpha_s s,  s(0) = 1,

with the forcing term ``f(s) = s sum_i w_i psi_i(s) / sum_i psi_i(s)`` (Gaussian RBFs in the
phase s, centres equally spaced in time) learned in the demonstration's frame. ``S`` is the
similarity (rotation and uniform scale) that maps the demonstrated ``g_d - x0_d`` onto the requested
``g - x0`` (Koutras & Doulgeri's spatial scaling): if ``y`` solves the demonstrated problem then
``x0 + S (y - x0_d)`` solves the new one exactly, so a new goal rotates and scales the shape instead
of shifting it, and a pure translation of start and goal translates it. ``alpha_s`` makes the phase
reach ``phase_end`` (default 1e-3) at ``tau``: the forcing term has died out when the motion ends.

Degenerate cases: a demonstration whose start and goal coincide (closer than ``min_span``) has no
frame to scale, so its shape is only translated (S = I); a requested goal equal to the requested
start with a non-degenerate demonstration collapses the motion onto that point (S = 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from wary.controller.base.checks import check_dim
from wary.controller.base.errors import ArrayCheckError, InputError
from wary.controller.skill.base import AttractorSkill, check_trajectory
from wary.controller.skill.dicts import check_keys, read_array, read_float
from wary.controller.skill.frames import similarity_between

GOAL_SCALINGS = ("similarity", "none")


@dataclass(frozen=True)
class DMP(AttractorSkill):
    """A fitted discrete DMP; build it with ``DMP.fit`` or ``DMP.from_dict``.

    Attributes
    ----------
    weights: (n_basis, d) forcing-term weights in the demonstration frame, m (tau^2 x'' units).
    start, goal: (d,) demonstrated start and goal, m.
    demo_duration: s.  alpha, beta: transformation-system gains (critically damped: beta = alpha/4).
    alpha_s: canonical-system decay.  overlap: value of one RBF at its neighbour's centre.
    goal_scaling: "similarity" (the correction) or "none" (classic DMP: the shape is shifted).
    min_span: m; a demonstrated |goal - start| at or below it counts as start == goal.
    """

    weights: np.ndarray
    start: np.ndarray
    goal: np.ndarray
    demo_duration: float
    alpha: float
    beta: float
    alpha_s: float
    overlap: float
    goal_scaling: str
    min_span: float

    kind: ClassVar[str] = "dmp"



    @property
    def n_basis(self) -> int:
        """Number of Gaussian basis functions."""
        return self.weights.shape[0]

    @classmethod
    def fit(
        cls,
        t: np.ndarray,
        x: np.ndarray,
        *,
        n_basis: int = 30,
        alpha: float = 25.0,
        beta: float | None = None,
        phase_end: float = 1e-3,
        overlap: float = 0.5,
        ridge: float = 1e-8,
        goal_scaling: str = "similarity",
    ) -> DMP:
        """Fit the forcing term to one trajectory by ridge regression.

        Parameters
        ----------
        t: (n,) strictly increasing times, s.  x: (n, d) positions, m (ideally ending at rest).
        n_basis: number of RBFs.  alpha: spring-damper gain; beta defaults to alpha/4.
        phase_end: phase value at the end of the motion, in (0, 1).
        overlap: RBF value at the neighbouring centre, in (0, 1).
        ridge: penalty on the forcing each basis produces at its centre, relative to the data term.
        goal_scaling: "similarity" (default) or "none".
        """
        t, x = check_trajectory(t, x)
        if n_basis < 2:
            raise ArrayCheckError(f"n_basis: expected >= 2, got {n_basis}")
        if not 0.0 < phase_end < 1.0 or not 0.0 < overlap < 1.0:
            raise ArrayCheckError("phase_end, overlap: expected values in (0, 1)")
        if goal_scaling not in GOAL_SCALINGS:
            raise ArrayCheckError(
                f"goal_scaling: expected one of {GOAL_SCALINGS}, got {goal_scaling!r}"
            )
        beta = alpha / 4.0 if beta is None else beta
        tau = float(t[-1] - t[0])
        x0, g = x[0], x[-1]
        xd = np.gradient(x, t, axis=0, edge_order=2)
        xdd = np.gradient(xd, t, axis=0, edge_order=2)
        target = tau**2 * xdd - alpha * (beta * (g - x) - tau * xd)
        alpha_s = -math.log(phase_end)
        centers, widths = _basis(n_basis, alpha_s, overlap)
        s = np.exp(-alpha_s * (t - t[0]) / tau)
        phi = _design(s, centers, widths)
        # penalise the forcing each weight produces at its own centre (w_i * c_i), so late bases,
        # whose design columns are scaled down by the small phase, are not over-regularised
        scale = math.sqrt(ridge * t.shape[0]) * centers
        a = np.vstack([phi, np.diag(scale)])
        b = np.vstack([target, np.zeros((n_basis, x.shape[1]))])
        w = np.linalg.lstsq(a, b, rcond=None)[0]
        extent = float(np.max(np.linalg.norm(x - x0, axis=1)))
        return cls(
            weights=w,
            start=x0.copy(),
            goal=g.copy(),
            demo_duration=tau,
            alpha=float(alpha),
            beta=float(beta),
            alpha_s=alpha_s,
            overlap=float(overlap),
            goal_scaling=goal_scaling,
            min_span=max(1e-9, 1e-3 * extent),
        )

    def forcing(self, s: np.ndarray) -> np.ndarray:
        """Return the demonstration-frame forcing term ``f (n, d)`` at phases ``s (n,)``."""
        centers, widths = _basis(self.n_basis, self.alpha_s, self.overlap)
        # einsum keeps these small products off the threaded BLAS, whose idle worker threads
        # spin on the other core (this machine has two, shared with the simulator)
        return np.einsum("nb,bd->nd", _design(s, centers, widths), self.weights)

    def similarity(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Return the (d, d) goal-change matrix S for a new ``start`` and ``goal`` (m)."""
        if self.goal_scaling == "none":
            return np.eye(self.dim)
        return similarity_between(self.goal - self.start, goal - start, self.min_span)

    def attractor(
        self, start: np.ndarray, goal: np.ndarray, duration: float, t: np.ndarray
    ) -> np.ndarray:
        """Return the attractor ``g + S f(s(t)) / (alpha beta)`` (n, d), m, at times ``t (n,)``."""
        s = np.exp(-self.alpha_s * t / duration)
        f = np.einsum("nd,ed->ne", self.forcing(s), self.similarity(start, goal))
        return goal[None, :] + f / (self.alpha * self.beta)

    def gains(self, duration: float) -> tuple[float, float]:
        """Return (stiffness alpha beta / tau^2 in 1/s^2, damping alpha / tau in 1/s)."""
        return self.alpha * self.beta / duration**2, self.alpha / duration

    def to_dict(self) -> dict[str, Any]:
        """Return plain floats and lists (YAML-serialisable)."""
        return {
            "kind": self.kind,
            "weights": self.weights.tolist(),
            "start": self.start.tolist(),
            "goal": self.goal.tolist(),
            "duration": self.demo_duration,
            "alpha": self.alpha,
            "beta": self.beta,
            "alpha_s": self.alpha_s,
            "overlap": self.overlap,
            "goal_scaling": self.goal_scaling,
            "min_span": self.min_span,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> DMP:
        """Rebuild from ``to_dict`` output; raises ``InputError`` naming the bad field."""
        keys = ("weights", "start", "goal", "duration", "alpha", "beta", "alpha_s", "overlap",
                "goal_scaling", "min_span")
        check_keys(d, cls.kind, keys)
        start = read_array(d, "start", (None,))
        try:
            check_dim("start", start.shape[0])
        except ArrayCheckError as exc:
            raise InputError(str(exc), field="start") from None
        weights = read_array(d, "weights", (None, start.shape[0]))
        if weights.shape[0] < 2:
            raise InputError("expected at least 2 basis weights", field="weights")
        scaling = d["goal_scaling"]
        if scaling not in GOAL_SCALINGS:
            raise InputError(
                f"expected one of {GOAL_SCALINGS}, got {scaling!r}", field="goal_scaling"
            )
        overlap = read_float(d, "overlap", positive=True)
        if overlap >= 1.0:
            raise InputError(f"expected a value in (0, 1), got {overlap}", field="overlap")
        return cls(
            weights=weights,
            start=start,
            goal=read_array(d, "goal", (start.shape[0],)),
            demo_duration=read_float(d, "duration", positive=True),
            alpha=read_float(d, "alpha", positive=True),
            beta=read_float(d, "beta", positive=True),
            alpha_s=read_float(d, "alpha_s", positive=True),
            overlap=overlap,
            goal_scaling=scaling,
            min_span=read_float(d, "min_span"),
        )


def _basis(n: int, alpha_s: float, overlap: float) -> tuple[np.ndarray, np.ndarray]:
    """RBF centres in phase (equally spaced in time) and widths giving ``overlap`` at neighbours."""
    centers = np.exp(-alpha_s * np.linspace(0.0, 1.0, n))
    gaps = np.abs(np.diff(centers))
    widths = -math.log(overlap) / gaps**2
    return centers, np.append(widths, widths[-1])


def _design(s: np.ndarray, centers: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """Design matrix (n, n_basis): phase-gated normalised RBF activations."""
    act = np.exp(-widths[None, :] * (s[:, None] - centers[None, :]) ** 2)
    # the late RBFs are extremely narrow in phase; a floor keeps the normalisation finite
    total = np.maximum(act.sum(axis=1, keepdims=True), 1e-300)
    return s[:, None] * act / total

