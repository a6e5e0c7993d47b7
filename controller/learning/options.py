"""The choices of ``wary learn`` (:class:`LearnOptions`), validated; their defaults are the project's.

Standard library only (the MPC defaults come from :mod:`wary.controller.model.defaults`), so that
the command line can show the defaults in its help without loading the learning pipeline.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from wary.controller.base.errors import InputError
from wary.controller.model import defaults

SKILLS = ("dmp", "dsgmr")
DENOISERS = ("nlpca", "mean")


@dataclass(frozen=True)
class LearnOptions:
    """Choices of ``wary learn``; a bad value raises an :class:`InputError` naming the field.

    Parameters
    ----------
    skill: "dmp" or "dsgmr". denoise: "nlpca" or "mean" (the ablation).
    dt: MPC step, s. horizon: H. max_iter: iLQR iterations per step. q: diag(Q) value, 1/m^2.
    qv: velocity-tracking weight. ra: effort weight. vel, acc: hard limits, m/s and m/s^2.
    workspace_margin: the workspace box is the demonstrations' bounding box grown by this, m.
    restarts: LM restarts from the best grid points. seed: seeds NLPCA.
    learn_q: also fit diag(Q) in a final joint refinement. Off by default: Q is only identifiable
        relative to the class weights, and on the shipped examples a jointly fitted Q came out
        35x weaker with near-hard walls, which fitted the training set better (1.8 -> 1.3 mm) but
        sent the tool to the wrong side of the chair in the held-out cat-and-chair scene
        (2.2 -> 17 mm).
    attract: classes learned as attracting (negative weight); None infers them from the
        demonstrations (:func:`wary.controller.learning.pipeline.response_signs`), () makes every
        class repel.
    standoff: class -> standoff (m, see :mod:`wary.controller.learning.pipeline`); None takes each
        class's from the catalogue.
    """

    skill: str = "dmp"
    denoise: str = "nlpca"
    dt: float = defaults.DT
    horizon: int = defaults.HORIZON
    max_iter: int = defaults.MAX_ITER
    tol: float = defaults.TOL
    q: float = 1e4
    qv: float = 10.0
    ra: float = 1e-3
    vel: float = 0.25
    acc: float = 3.0
    workspace_margin: float = 0.05
    restarts: int = 2
    seed: int = 0
    learn_q: bool = False
    attract: tuple[str, ...] | None = None
    standoff: dict[str, float] | None = None

    def __post_init__(self) -> None:
        for name, allowed in (("skill", SKILLS), ("denoise", DENOISERS)):
            if getattr(self, name) not in allowed:
                raise InputError(f"expected one of {', '.join(allowed)}, got {getattr(self, name)!r}", field=name)
        for name in ("dt", "tol", "q", "qv", "ra", "vel", "acc"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise InputError(f"expected a positive number, got {value!r}", field=name)
        # the same bounds as a model file's (ControllerFile): a model learned here can be read back
        for name, least in (("horizon", 2), ("max_iter", 1), ("restarts", 0)):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= least):
                raise InputError(f"expected an integer >= {least}, got {value!r}", field=name)
        if not (math.isfinite(self.workspace_margin) and self.workspace_margin >= 0):
            raise InputError(f"expected a margin >= 0 m, got {self.workspace_margin!r}", field="workspace_margin")
