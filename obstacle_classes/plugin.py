"""The reward-plugin interface and the built-in plugins (Gaussian, keep-out).

A plugin supplies a pydantic schema for its parameters and turns validated parameters into a
:class:`Term`: either one of the compiled kernels of :mod:`wary.controller.problem.reward` (fast path,
evaluated inside the MPC iterations) or, for third-party plugins, a Python ``evaluate`` that
returns value, gradient and PSD Hessian in the feature and is linearised once per control step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator
from wary.controller.base.checks import check_spd
from wary.controller.problem.reward import KIND_GAUSSIAN, KIND_KEEPOUT, KIND_QUADRATIC, gaussian_term, keepout_term


@dataclass(frozen=True)
class Term:
    """A class's reward term for a d-dimensional feature.

    Parameters
    ----------
    kind: a ``KIND_*`` code of :mod:`wary.controller.problem.reward`.
    weight: term weight. precision: (d, d), 1/m^2 (Gaussian). margin: m (keep-out).
    plugin: the plugin instance, for ``KIND_QUADRATIC`` terms evaluated in Python.
    params: the validated parameters, passed back to ``plugin.evaluate``.
    frame: "world" (precision in the arm's axes), "path" (along/across the nominal path where
        it passes the obstacle; see :mod:`wary.controller.problem.path_frame`) or "object" (in the
        object's own axes, its detected or scene orientation;
        :func:`wary.controller.obstacles.terms.object_frame`).
    """

    kind: int
    weight: float
    precision: np.ndarray
    margin: float = 0.0
    plugin: ObstacleClassPlugin | None = None
    params: BaseModel | None = None
    frame: str = "world"

    @property
    def is_quadratic(self) -> bool:
        """True for a Python-evaluated term that the controller linearises once per control step."""
        return self.kind == KIND_QUADRATIC

    def evaluate(self, features: np.ndarray):
        """Value (n,), gradient (n, d) and PSD Hessian (n, d, d) of the term at features (n, d)."""
        if self.kind == KIND_GAUSSIAN:
            return gaussian_term(features, self.weight, self.precision)
        if self.kind == KIND_KEEPOUT:
            return keepout_term(features, self.weight, self.margin)
        assert self.plugin is not None and self.params is not None
        return self.plugin.evaluate(self.params, features)


class ObstacleClassPlugin:
    """Base class of reward plugins. Subclass, set ``name`` and ``Params``, implement ``term``.

    Third-party plugins with their own reward implement ``evaluate`` and return
    ``Term(KIND_QUADRATIC, weight, zeros, plugin=self, params=params)`` from ``term``; the
    controller then fits a convex quadratic model of ``evaluate`` once per control step at the
    previous plan (:mod:`wary.controller.obstacles.terms`). The feature is the vector from the
    nearest point of the object's geometry to the tool (or from its centre, per the class YAML's
    ``feature`` key), in metres, 2-D or 3-D.
    """

    name: ClassVar[str]
    Params: ClassVar[type[BaseModel]]
    # Class documents (the class YAML schema as dicts) that the plugin ships; catalogued with origin "plugin".
    classes: ClassVar[tuple[dict, ...]] = ()

    def reach(self, params: BaseModel) -> float:
        """Distance from the object (m) within which the term pushes the tool away; 0 if it never repels.

        Used to pick the most conservative class for unknown labels and to skip exact distance
        queries where the term is negligible. The default (0) means "unknown": such a plugin is
        never chosen as the default class, and its features are always computed.
        """
        return 0.0

    def term(self, params: BaseModel, dim: int) -> Term:
        """The reward term for validated ``params`` in a ``dim``-dimensional feature space."""
        raise NotImplementedError

    def evaluate(self, params: BaseModel, features: np.ndarray):
        """Value (n,), gradient (n, d) and PSD Hessian (n, d, d) at features (n, d), m."""
        raise NotImplementedError(f"plugin {self.name!r} has no Python evaluate()")


def _square(v: list[list[float]]) -> list[list[float]]:
    n = len(v)
    if n not in (2, 3) or any(len(row) != n for row in v):
        raise ValueError(f"expected a 2x2 or 3x3 matrix, got {[len(r) for r in v]} rows")
    return v


class GaussianParams(BaseModel):
    """Parameters of the paper's Gaussian term ``w exp(-f^T R^-1 f)``.

    weight: w; positive repels, negative attracts. covariance: R (d, d), m^2, positive definite.
    A 3x3 covariance used by a planar (2-D) model acts on the plane z = 0 through the obstacle:
    the 2-D term is the 3-D term evaluated at ``f = (f_x, f_y, 0)``, whose precision is the leading
    2x2 block of ``R^-1`` (not the inverse of R's leading block; the two agree when z is
    uncorrelated with x and y).
    frame: "world" (R in the arm's axes), "path" (axes along the nominal path where it passes
    the obstacle and across it toward the obstacle; what ``wary learn`` writes) or "object" (the
    object's own axes, from its orientation: a class elongated along a box's long side stays so
    however the box is turned; a planar task sees the object's yaw only).
    """

    model_config = ConfigDict(extra="forbid")

    weight: float
    covariance: list[list[float]]
    frame: Literal["world", "path", "object"] = "world"

    @field_validator("covariance")
    @classmethod
    def _spd(cls, v: list[list[float]]) -> list[list[float]]:
        _square(v)
        check_spd("covariance", np.array(v, float))
        return v


class KeepOutParams(BaseModel):
    """Parameters of the keep-out barrier ``w (m - |f|)^2`` inside margin m (metres)."""

    model_config = ConfigDict(extra="forbid")

    weight: float = Field(gt=0)
    margin: float = Field(gt=0)


def planar_precision(covariance: np.ndarray, dim: int) -> np.ndarray:
    """Precision (dim, dim), 1/m^2, of a covariance (k, k), m^2, restricted to the first ``dim`` axes.

    The restriction is the slice z = 0 (leading block of the precision); a 2x2 covariance cannot
    serve a 3-D model (there is no information about z).
    """
    k = covariance.shape[0]
    if k < dim:
        raise ValueError(f"covariance: a {k}-D matrix cannot serve a {dim}-D model")
    return np.linalg.inv(covariance)[:dim, :dim]


class GaussianPlugin(ObstacleClassPlugin):
    """The paper's adaptation term (eq. 3): repulsive for ``weight > 0``, attractive below."""

    name = "gaussian"
    Params = GaussianParams

    def term(self, params: GaussianParams, dim: int) -> Term:
        precision = planar_precision(np.array(params.covariance, float), dim)
        return Term(KIND_GAUSSIAN, float(params.weight), precision, frame=params.frame)

    def reach(self, params: GaussianParams) -> float:
        # The term falls to 1/e at one "standard width" sqrt(lambda_max(R)) along its widest axis.
        if params.weight <= 0:
            return 0.0
        return float(np.sqrt(np.linalg.eigvalsh(np.array(params.covariance, float)).max()))

    def evaluate(self, params: GaussianParams, features: np.ndarray):
        d = features.shape[1]
        return self.term(params, d).evaluate(features)


class KeepOutPlugin(ObstacleClassPlugin):
    """A hard-margin barrier: zero outside ``margin``, quadratic penalty inside."""

    name = "keepout"
    Params = KeepOutParams

    def term(self, params: KeepOutParams, dim: int) -> Term:
        return Term(KIND_KEEPOUT, float(params.weight), np.zeros((dim, dim)), float(params.margin))

    def reach(self, params: KeepOutParams) -> float:
        return float(params.margin)

    def evaluate(self, params: KeepOutParams, features: np.ndarray):
        return keepout_term(features, params.weight, params.margin)


# Registered in every Registry (see registry.Registry._load_builtins).
BUILTIN_PLUGINS: tuple[type[ObstacleClassPlugin], ...] = (GaussianPlugin, KeepOutPlugin)
