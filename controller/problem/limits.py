"""Hard limits of the double integrator: acceleration, velocity and a workspace box, per axis."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from wary.controller.base.checks import check_array, check_dim


@dataclass(frozen=True)
class Limits:
    """Hard limits, per axis: ``|a| <= acc``, ``|v| <= vel``, ``lower <= p <= upper``.

    Parameters
    ----------
    acc: (d,) m/s^2. vel: (d,) m/s. lower, upper: (d,) workspace box, m.
    """

    acc: np.ndarray
    vel: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self):
        d = check_dim("limits", np.asarray(self.acc).shape[0])
        for name in ("acc", "vel", "lower", "upper"):
            object.__setattr__(self, name, check_array(f"limits.{name}", getattr(self, name), (d,)))
        if np.any(self.acc <= 0) or np.any(self.vel <= 0):
            raise ValueError("limits: acc and vel must be positive")
        if np.any(self.upper <= self.lower):
            raise ValueError("limits: upper must exceed lower on every axis")

    @property
    def dim(self) -> int:
        return int(self.acc.shape[0])

    @classmethod
    def uniform(cls, dim: int, acc: float, vel: float, lower, upper) -> Limits:
        """Same acceleration and velocity limit on every axis."""
        full = np.full(dim, 1.0)
        return cls(full * acc, full * vel, np.asarray(lower, float), np.asarray(upper, float))

    def contains(self, p: np.ndarray, tol: float = 0.0) -> bool:
        """True if every position row of ``p`` (..., d) lies in the workspace box (+ tol, m)."""
        return bool(np.all(p >= self.lower - tol) and np.all(p <= self.upper + tol))
