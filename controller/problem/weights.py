"""Quadratic weights of the MPC cost: position tracking Q, velocity tracking Qv, effort Ra."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from wary.controller.base.checks import check_spd


@dataclass(frozen=True)
class Weights:
    """Quadratic weights: position tracking Q (1/m^2), velocity tracking Qv (s^2/m^2), effort Ra (s^4/m^2)."""

    Q: np.ndarray
    Qv: np.ndarray
    Ra: np.ndarray

    def __post_init__(self):
        d = np.asarray(self.Q).shape[0]
        object.__setattr__(self, "Q", check_spd("weights.Q", self.Q, d))
        object.__setattr__(self, "Qv", check_spd("weights.Qv", self.Qv, d))
        object.__setattr__(self, "Ra", check_spd("weights.Ra", self.Ra, d))

    @classmethod
    def isotropic(cls, dim: int, q: float, qv: float, ra: float) -> Weights:
        eye = np.eye(dim)
        return cls(q * eye, qv * eye, ra * eye)
