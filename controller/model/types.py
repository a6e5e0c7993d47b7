"""A learned model in memory: the nominal skill, the controller settings, the learned classes.

These are the types ``wary learn`` produces and ``wary plan`` / ``wary run`` consume; reading and
writing them is :mod:`wary.controller.model.files`. Nothing here depends on how a model is learned.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from wary.controller.problem.limits import Limits
from wary.controller.problem.weights import Weights
from wary.controller.skill import SkillModel


@dataclass(frozen=True)
class ControllerSettings:
    """What the closed-loop controller needs besides the reward: horizon, step, caps, limits.

    Parameters
    ----------
    horizon: H, steps. dt: s. max_iter: iLQR iterations per step. tol: solver tolerance.
    limits: hard limits. qv: velocity-tracking weight (s^2/m^2). ra: effort weight (s^4/m^2).
    """

    horizon: int
    dt: float
    max_iter: int
    tol: float
    limits: Limits
    qv: float
    ra: float

    def weights(self, q_diag: np.ndarray) -> Weights:
        d = len(q_diag)
        return Weights(np.diag(q_diag), self.qv * np.eye(d), self.ra * np.eye(d))


@dataclass(frozen=True)
class ClassParams:
    """A class's Gaussian term: weight w and covariance R (d, d), m^2."""

    weight: float
    covariance: np.ndarray

    @property
    def precision(self) -> np.ndarray:
        return np.linalg.inv(self.covariance)


@dataclass(frozen=True)
class Model:
    """A learned model in memory.

    Parameters
    ----------
    skill: the nominal skill. dim: d. duration: demonstrated duration, s.
    settings: the closed-loop controller (what plan runs and IOC fitted).
    q: (d,) diagonal of Q. classes: learned class parameters by name.
    default_class: class for unknown labels, or None (the catalogue's rule decides).
    frame: the demonstrations' frame. training: a report of the fit.
    standoffs: class -> standoff, m (classes with one). features: class -> feature (those not ``centre``).
    class_keys: class -> the further keys its class file carries (geometry, safety_margin,
        collision_check, catch; :data:`wary.controller.model.files.CARRIED_KEYS`), for classes
        learned from a definition the learner was given.
    class_files: further files of the model's ``obstacle_classes/`` (name -> bytes): the class files
        and meshes ``wary learn`` copied from the demonstrations' own class folder.
    """

    skill: SkillModel
    dim: int
    duration: float
    settings: ControllerSettings
    q: np.ndarray
    classes: dict[str, ClassParams]
    default_class: str | None = None
    frame: str | None = None
    training: dict | None = None
    standoffs: dict[str, float] | None = None
    features: dict[str, str] | None = None
    class_keys: dict[str, dict] | None = None
    class_files: dict[str, bytes] | None = None
