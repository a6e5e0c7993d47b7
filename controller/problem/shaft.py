"""The instrument's shaft in the reward: an obstacle term evaluated at the shaft's point nearest the obstacle.

A da Vinci instrument is the segment from the remote centre of motion (the origin of ``PSM1_base``)
to the tool tip ``x`` (3,) m. For an obstacle whose anchor is ``a`` (3,) m (its centre, or the
nearest point of its geometry), the instrument's point nearest the anchor is::

    q(x) = t* x,   t* = clip((a . x) / (x . x), 0, 1)

the tip itself (``t* = 1``) when the anchor lies beyond the tip along the shaft, the RCM
(``t* = 0``) when it lies behind it. The shaft-aware term is the class's term on the feature
``f = q(x) - a`` instead of ``x - a``: where the obstacle is nearest the tip it is the tip's term
exactly, and a tall object beside the shaft above the tip now repels the shaft. Its derivatives
go through the tip position by the chain rule, ``grad_x = J^T grad_f`` with ``J = dq/dx``::

    J = (x a^T + (a . x) I) / (x . x) - 2 (a . x) x x^T / (x . x)^2     (0 < t* < 1)
    J = I (t* = 1),   J = 0 (t* = 0)

so the gradient is exact (``q`` is continuous, and so is ``J`` away from the two ends' switches).
Hessians are ``J^T H_f J`` (the exact one and the PSD surrogate of
:func:`wary.controller.problem.reward.obstacle_term_parts`), dropping the curvature of ``q``
itself: a Gauss-Newton step, which keeps the surrogate positive semi-definite. The shaft's radius
(4.2 mm) is not subtracted: the term keeps the learned clearance between the object and the
shaft's axis, as the tip's term does for the tip point; the FCL check (tip sphere and shaft capsule
with their radii) is what guarantees contact-free motion.

Compiled with numba, for the MPC's inner loop (:func:`shaft_term_parts`, the same calling
convention as ``obstacle_term_parts``); :func:`shaft_terms` is the numpy wrapper. 3-D only: a
planar task has no shaft.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from wary.controller.base.checks import check_array
from wary.controller.base.kernel_arrays import kernel_array
from wary.controller.problem.reward import (
    KIND_MASK,
    KIND_QUADRATIC,
    PARTS_GRADIENT,
    PARTS_HESSIANS,
    PARTS_VALUE,
    SHAFT_FLAG,
    obstacle_term_parts,
)


@njit(cache=True, nogil=True, inline="always")
def shaft_point(x, a, q, J):
    """The point ``q`` (3,) of the segment from the origin to ``x`` (3,) nearest ``a`` (3,), its Jacobian
    ``J = dq/dx`` (3, 3) written in place; returns ``t*`` in [0, 1]."""
    xx = x[0] * x[0] + x[1] * x[1] + x[2] * x[2]
    ax = a[0] * x[0] + a[1] * x[1] + a[2] * x[2]
    if xx <= 1e-18 or ax <= 0.0:
        for i in range(3):
            q[i] = 0.0
            for j in range(3):
                J[i, j] = 0.0
        return 0.0
    if ax >= xx:
        for i in range(3):
            q[i] = x[i]
            for j in range(3):
                J[i, j] = 1.0 if i == j else 0.0
        return 1.0
    t = ax / xx
    for i in range(3):
        q[i] = t * x[i]
        for j in range(3):
            J[i, j] = (x[i] * a[j] + (ax if i == j else 0.0)) / xx - 2.0 * ax * x[i] * x[j] / (xx * xx)
    return t


@njit(cache=True, nogil=True)
def shaft_term_parts(kind, weight, prec, margin, qg, qH, o, h, x, anchor, parts, g_out, He_out, Hp_out, work):
    """Obstacle ``o``'s term at step ``h`` on the shaft's point nearest ``anchor`` (3,), tip at ``x`` (3,).

    Adds the gradient with respect to the tip (3,) into ``g_out`` (``parts`` >= PARTS_GRADIENT) and
    ``J^T He J``, ``J^T Hp J`` (3, 3) into ``He_out``, ``Hp_out`` (PARTS_HESSIANS); returns the value.
    The arrays are an ObstacleSet's, as for ``obstacle_term_parts``. ``work`` (7, 3, 3) is scratch.
    """
    q = work[0, 0]
    f = work[0, 1]
    pf = work[0, 2]
    J = work[1]
    g = work[2, 0]
    He = work[3]
    Hp = work[4]
    shaft_point(x, anchor, q, J)
    for i in range(3):
        f[i] = q[i] - anchor[i]
        g[i] = 0.0
        for j in range(3):
            He[i, j] = 0.0
            Hp[i, j] = 0.0
    val = obstacle_term_parts(kind, weight, prec, margin, qg, qH, o, h, f, parts, g, He, Hp, pf)
    if parts == PARTS_VALUE:
        return val
    for j in range(3):
        acc = 0.0
        for i in range(3):
            acc += J[i, j] * g[i]
        g_out[j] += acc
    if parts == PARTS_HESSIANS:
        tmp_e = work[5]
        tmp_p = work[6]
        for i in range(3):  # H J
            for j in range(3):
                se = 0.0
                sp = 0.0
                for k in range(3):
                    se += He[i, k] * J[k, j]
                    sp += Hp[i, k] * J[k, j]
                tmp_e[i, j] = se
                tmp_p[i, j] = sp
        for i in range(3):  # J^T (H J)
            for j in range(3):
                se = 0.0
                sp = 0.0
                for k in range(3):
                    se += J[k, i] * tmp_e[k, j]
                    sp += J[k, i] * tmp_p[k, j]
                He_out[i, j] += se
                Hp_out[i, j] += sp
    return val


def instrument_kinds(kind: np.ndarray, weight: np.ndarray, at_instrument: np.ndarray) -> np.ndarray:
    """The solver's kind codes (n,) of terms ``kind`` (n,) with weights ``weight`` (n,): ``SHAFT_FLAG`` set where
    ``at_instrument`` (n,) bool (a 3-D class with ``instrument: true``) and the term repels and is not a plugin's
    quadratic model (what should reach an attracting object is the tip; a quadratic model is a linearisation in
    the tip's feature). The one rule for the controller (``HorizonObstacles``) and the IOC."""
    kind = np.asarray(kind, np.int64)
    flag = np.asarray(at_instrument, bool) & (np.asarray(weight, float) > 0) & ((kind & KIND_MASK) != KIND_QUADRATIC)
    return np.where(flag, kind | SHAFT_FLAG, kind).astype(np.int64)


def shaft_terms(obstacles, h: int, x: np.ndarray, parts: int = PARTS_HESSIANS):
    """Sum of every obstacle's shaft-aware term at step ``h``, tip ``x`` (3,) m: (value, gradient (3,),
    exact Hessian (3, 3), PSD surrogate (3, 3)), from an ObstacleSet ``obstacles`` (3-D, unfaded).

    The numpy face of :func:`shaft_term_parts` (tests, figures); ``parts`` as there.
    """
    x = check_array("x", x, (3,))
    if obstacles.anchors.shape[-1] != 3:
        raise ValueError("shaft_terms: a planar task has no shaft (the obstacle set is not 3-D)")
    g, He, Hp = np.zeros(3), np.zeros((3, 3)), np.zeros((3, 3))
    work = np.zeros((7, 3, 3))
    val = 0.0
    for o in range(obstacles.kind.shape[0]):
        val += shaft_term_parts(obstacles.kind, obstacles.weight, obstacles.precision, obstacles.margin,
                                obstacles.quad_g, obstacles.quad_H, o, int(h), x,
                                kernel_array(obstacles.anchors[h, o]), int(parts), g, He, Hp, work)
    return float(val), g, He, Hp


__all__ = ["PARTS_GRADIENT", "PARTS_HESSIANS", "PARTS_VALUE", "instrument_kinds", "shaft_point", "shaft_term_parts",
           "shaft_terms"]
