"""Build a tiny third-party distribution at test time: a package plus a ``*.dist-info`` with entry points.

The package defines ``inverse_square``, a plugin with its own Python reward (a KIND_QUADRATIC term
linearised once per control step), and ships one class, ``drone``. Putting the folder on sys.path
is all an installed distribution amounts to for ``importlib.metadata``.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

PLUGIN_SOURCE = textwrap.dedent(
    '''
    import numpy as np
    from pydantic import BaseModel, ConfigDict, Field
    from wary.controller.problem.reward import KIND_QUADRATIC
    from wary.obstacle_classes.plugin import ObstacleClassPlugin, Term


    class InverseSquareParams(BaseModel):
        model_config = ConfigDict(extra="forbid")
        weight: float = Field(gt=0)
        softening: float = Field(gt=0)   # m


    class InverseSquarePlugin(ObstacleClassPlugin):
        """Cost w / (|f|^2 + eps^2): a long-range repulsion no built-in kernel provides."""

        name = "inverse_square"
        Params = InverseSquareParams
        classes = (
            {"name": "drone", "plugin": "inverse_square",
             "parameters": {"weight": 0.0002, "softening": 0.01},
             "geometry": {"type": "sphere", "radius": 0.01}, "safety_margin": 0.004},
        )
        calls = 0

        def term(self, params, dim):
            return Term(KIND_QUADRATIC, params.weight, np.zeros((dim, dim)), plugin=self, params=params)

        def evaluate(self, params, features):
            type(self).calls += 1
            f = np.asarray(features, float)
            q = (f * f).sum(axis=1) + params.softening ** 2
            value = params.weight / q
            grad = -2.0 * params.weight * f / q[:, None] ** 2
            # PSD part of the exact Hessian: the rank-one curvature along f.
            hess = 8.0 * params.weight * f[:, :, None] * f[:, None, :] / q[:, None, None] ** 3
            return value, grad, hess

        def reach(self, params):
            return 0.05
    '''
)


def make_distribution(root: Path, *, package: str = "wary_testplugin", entry_points: str | None = None) -> Path:
    """Write the package and its dist-info under ``root``; return ``root`` (to put on sys.path)."""
    pkg = root / package
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text(PLUGIN_SOURCE)
    info = root / f"{package}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {package.replace('_', '-')}\nVersion: 0.1\n")
    if entry_points is None:
        entry_points = f"[wary.obstacle_classes]\ninverse_square = {package}:InverseSquarePlugin\n"
    (info / "entry_points.txt").write_text(entry_points)
    return root
