"""The reward (as a cost to minimise): a nominal tracking term plus one term per obstacle.

Cost of a tool position ``x`` (m) at horizon step ``h``::

    c(x) = (x - x_n[h])^T Q (x - x_n[h])  +  sum_o  phi_{kind_o}(f_o(x))

with ``f_o(x) = x - a_o[h]`` the obstacle feature: the vector from the obstacle's anchor point
(its position for a point obstacle, the nearest point of its geometry for a shaped one) to the
tool. The reward of the paper is ``R = -c``. Kinds of obstacle term:

* ``KIND_GAUSSIAN``: ``w exp(-f^T P f)`` with precision ``P = R_c^-1`` (paper eq. 3); ``w > 0``
  repels, ``w < 0`` attracts.
* ``KIND_KEEPOUT``: ``w (m - |f|)^2`` inside the margin ``m``, zero outside: a hard-margin barrier.
* ``KIND_QUADRATIC``: a convex quadratic model ``g^T (f - f0) + 1/2 (f - f0)^T H (f - f0)``
  supplied per horizon step by a third-party plugin (linearised once per control step).

Every term returns its value, gradient and a positive semi-definite Gauss-Newton Hessian; the
exact Hessian of the Gaussian bump is indefinite, which would break the Riccati recursion.
The kernels are numba-compiled so that the MPC's inner loop can call them; the vectorised
wrappers below take and return plain numpy arrays.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from wary.controller.base.checks import check_array

KIND_GAUSSIAN = 0
KIND_KEEPOUT = 1
KIND_QUADRATIC = 2

KIND_NAMES = {"gaussian": KIND_GAUSSIAN, "keepout": KIND_KEEPOUT, "quadratic": KIND_QUADRATIC}
# An ObstacleSet's kind code with this bit set is evaluated on the instrument's shaft point nearest the
# anchor, not at the tip (3-D only: wary.controller.problem.shaft); the term itself is ``kind & KIND_MASK``.
SHAFT_FLAG = 8
KIND_MASK = 7


@njit(cache=True, nogil=True)
def obstacle_term(kind, weight, P, margin, f, qg, qH, g_out, H_out):
    """Value of one obstacle term at feature ``f`` (d,); adds gradient and PSD Hessian into outputs.

    Parameters
    ----------
    kind: KIND_* code. weight: w (cost units). P: (d, d) precision (1/m^2, Gaussian only).
    margin: keep-out margin, m. qg, qH: (d,), (d, d) quadratic-model gradient and Hessian
    (KIND_QUADRATIC only; ``f`` is then the offset from the linearisation point).
    g_out: (d,) gradient accumulator. H_out: (d, d) Hessian accumulator.
    """
    return obstacle_term_h(kind, weight, P, margin, f, qg, qH, g_out, H_out, False)


@njit(cache=True, nogil=True, inline="always")
def _row_dot(P, i, f):
    """``(P f)_i``, summed over j in order."""
    acc = 0.0
    for j in range(f.shape[0]):
        acc += P[i, j] * f[j]
    return acc


@njit(cache=True, nogil=True)
def obstacle_term_h(kind, weight, P, margin, f, qg, qH, g_out, H_out, exact):
    """:func:`obstacle_term` with a choice of Hessian: ``exact`` gives the true (possibly
    indefinite) second derivative, used for implicit differentiation at a converged plan.
    """
    d = f.shape[0]
    kind = kind & KIND_MASK
    if kind == KIND_GAUSSIAN:
        # P f is recomputed where it is needed instead of kept in an array: this runs for every
        # obstacle at every horizon step of every rollout, where an allocation costs more than d^2
        # multiplications (the sums are in the same order, so the results are the same to the bit).
        s = 0.0
        for i in range(d):
            s += f[i] * _row_dot(P, i, f)
        e = weight * np.exp(-s)
        for i in range(d):
            g_out[i] += -2.0 * e * _row_dot(P, i, f)
        if exact:
            for i in range(d):
                pf_i = _row_dot(P, i, f)
                for j in range(d):
                    H_out[i, j] += e * (4.0 * pf_i * _row_dot(P, j, f) - 2.0 * P[i, j])
        elif weight >= 0.0:
            # PSD surrogate: the rank-one part along Pf. Gauss-Newton of the residual
            # sqrt(w) exp(-s/2) gives 2 w e; outside the inflection (s > 1) the exact curvature
            # along Pf, 2 w e (2 - 1/s), is larger and converges faster, so take the larger one.
            scale = 2.0 * e * max(1.0, 2.0 - 1.0 / max(s, 1e-12))
            for i in range(d):
                pf_i = _row_dot(P, i, f)
                for j in range(d):
                    H_out[i, j] += scale * pf_i * _row_dot(P, j, f)
        else:
            # Attractive well: keep the convex part 2|w|e P of the exact Hessian.
            for i in range(d):
                for j in range(d):
                    H_out[i, j] += -2.0 * e * P[i, j]
        return e
    if kind == KIND_KEEPOUT:
        r2 = 0.0
        for i in range(d):
            r2 += f[i] * f[i]
        r = np.sqrt(r2)
        if r >= margin:
            return 0.0
        gap = margin - r
        if r < 1e-12:
            return weight * gap * gap
        for i in range(d):
            n_i = f[i] / r
            g_out[i] += -2.0 * weight * gap * n_i
            for j in range(d):
                n_j = f[j] / r
                H_out[i, j] += 2.0 * weight * n_i * n_j
                if exact:
                    # curvature of |f| itself: (I - n n^T) / r
                    H_out[i, j] -= 2.0 * weight * gap * ((1.0 if i == j else 0.0) - n_i * n_j) / r
        return weight * gap * gap
    # KIND_QUADRATIC
    val = 0.0
    for i in range(d):
        acc = qg[i]
        for j in range(d):
            acc += qH[i, j] * f[j]
            H_out[i, j] += qH[i, j]
        g_out[i] += acc
        val += f[i] * (qg[i] + 0.5 * (acc - qg[i]))
    return val


# What :func:`obstacle_term_parts` computes besides the value (the solver's inner loops need
# different parts: a rollout only the value, L-BFGS the gradient, the Riccati pass both Hessians).
PARTS_VALUE = 0
PARTS_GRADIENT = 1
PARTS_HESSIANS = 2


@njit(cache=True, nogil=True, inline="always")
def obstacle_term_parts(kind, weight, prec, margin, qg, qH, o, h, f, parts, g_out, He_out, Hp_out, pf):
    """Value of obstacle ``o``'s term at horizon step ``h`` and feature ``f`` (d,); with ``parts`` >=
    PARTS_GRADIENT adds its gradient into ``g_out`` (d,), with PARTS_HESSIANS also its exact Hessian
    into ``He_out`` and the PSD surrogate of :func:`obstacle_term_h` into ``Hp_out`` (d, d).

    The arrays are an :class:`~wary.controller.problem.obstacle_set.ObstacleSet`'s: ``kind``,
    ``weight``, ``margin`` (n,), ``prec`` (n, d, d), ``qg`` (H+1, n, d), ``qH`` (H+1, n, d, d).
    The same numbers as :func:`obstacle_term_h` (the same sums in the same order), without the
    parts not asked for, and indexed in place rather than through views (this runs for every
    obstacle at every horizon step of every rollout). ``pf`` (d,) is a work buffer.
    """
    d = f.shape[0]
    weight_o = weight[o]
    kind_o = kind[o] & KIND_MASK
    if kind_o == KIND_GAUSSIAN:
        s = 0.0
        for i in range(d):
            acc = 0.0
            for j in range(d):
                acc += prec[o, i, j] * f[j]
            pf[i] = acc
            s += f[i] * acc
        e = weight_o * np.exp(-s)
        if parts == PARTS_VALUE:
            return e
        for i in range(d):
            g_out[i] += -2.0 * e * pf[i]
        if parts == PARTS_HESSIANS:
            for i in range(d):
                for j in range(d):
                    He_out[i, j] += e * (4.0 * pf[i] * pf[j] - 2.0 * prec[o, i, j])
            if weight_o >= 0.0:
                scale = 2.0 * e * max(1.0, 2.0 - 1.0 / max(s, 1e-12))
                for i in range(d):
                    for j in range(d):
                        Hp_out[i, j] += scale * pf[i] * pf[j]
            else:
                for i in range(d):
                    for j in range(d):
                        Hp_out[i, j] += -2.0 * e * prec[o, i, j]
        return e
    if kind_o == KIND_KEEPOUT:
        r2 = 0.0
        for i in range(d):
            r2 += f[i] * f[i]
        r = np.sqrt(r2)
        m = margin[o]
        if r >= m:
            return 0.0
        gap = m - r
        if r < 1e-12 or parts == PARTS_VALUE:
            return weight_o * gap * gap
        for i in range(d):
            n_i = f[i] / r
            g_out[i] += -2.0 * weight_o * gap * n_i
            if parts == PARTS_HESSIANS:
                for j in range(d):
                    n_j = f[j] / r
                    psd = 2.0 * weight_o * n_i * n_j
                    Hp_out[i, j] += psd
                    He_out[i, j] += psd
                    He_out[i, j] -= 2.0 * weight_o * gap * ((1.0 if i == j else 0.0) - n_i * n_j) / r
        return weight_o * gap * gap
    # KIND_QUADRATIC
    val = 0.0
    for i in range(d):
        acc = qg[h, o, i]
        for j in range(d):
            acc += qH[h, o, i, j] * f[j]
            if parts == PARTS_HESSIANS:
                He_out[i, j] += qH[h, o, i, j]
                Hp_out[i, j] += qH[h, o, i, j]
        if parts != PARTS_VALUE:
            g_out[i] += acc
        val += f[i] * (qg[h, o, i] + 0.5 * (acc - qg[h, o, i]))
    return val


@njit(cache=True, nogil=True)
def gaussian_grad_param_derivative(weight, P, f, dw, dP, out):
    """Derivative of the Gaussian term's gradient (d,) with respect to each parameter.

    ``grad = -2 w e P f`` with ``e = exp(-f^T P f)``; for parameter j with ``dw[j] = dw/dtheta_j``
    and ``dP[:, :, j] = dP/dtheta_j``, adds ``d grad / d theta_j`` into ``out[:, j]`` (d, n_params).
    """
    d = f.shape[0]
    n_par = dw.shape[0]
    Pf = np.zeros(d)
    s = 0.0
    for i in range(d):
        for k in range(d):
            Pf[i] += P[i, k] * f[k]
        s += f[i] * Pf[i]
    e = np.exp(-s)
    dPf = np.empty(d)
    for j in range(n_par):
        fdPf = 0.0
        for i in range(d):
            acc = 0.0
            for k in range(d):
                acc += dP[i, k, j] * f[k]
            dPf[i] = acc
            fdPf += f[i] * acc
        for i in range(d):
            out[i, j] += -2.0 * e * (dw[j] * Pf[i] + weight * (dPf[i] - fdPf * Pf[i]))


@njit(cache=True, nogil=True)
def _evaluate(kind, weight, P, margin, F):
    n, d = F.shape
    c = np.zeros(n)
    g = np.zeros((n, d))
    H = np.zeros((n, d, d))
    qg = np.zeros(d)
    qH = np.zeros((d, d))
    for k in range(n):
        c[k] = obstacle_term(kind, weight, P, margin, F[k], qg, qH, g[k], H[k])
    return c, g, H


def gaussian_term(features: np.ndarray, weight: float, precision: np.ndarray):
    """Gaussian obstacle cost ``w exp(-f^T P f)`` over many features.

    Parameters
    ----------
    features: (n, d) feature vectors f, m.
    weight: w; positive repels, negative attracts.
    precision: (d, d) positive-definite P = R_c^-1, 1/m^2.

    Returns
    -------
    (c (n,), grad (n, d), psd_hessian (n, d, d))
    """
    F = check_array("features", features, (None, None))
    P = check_array("precision", precision, (F.shape[1], F.shape[1]))
    return _evaluate(KIND_GAUSSIAN, float(weight), P, 0.0, F)


def keepout_term(features: np.ndarray, weight: float, margin: float):
    """Keep-out barrier cost ``w (m - |f|)^2`` for ``|f| < m`` over many features.

    Parameters
    ----------
    features: (n, d) feature vectors, m. weight: w > 0. margin: m, metres.

    Returns
    -------
    (c (n,), grad (n, d), psd_hessian (n, d, d))
    """
    F = check_array("features", features, (None, None))
    d = F.shape[1]
    return _evaluate(KIND_KEEPOUT, float(weight), np.zeros((d, d)), float(margin), F)


def tracking_term(x: np.ndarray, x_ref: np.ndarray, Q: np.ndarray):
    """Nominal tracking cost ``(x - x_n)^T Q (x - x_n)`` row by row.

    Parameters
    ----------
    x, x_ref: (n, d) positions and their nominal points, m. Q: (d, d) SPD weight, 1/m^2.

    Returns
    -------
    (c (n,), grad (n, d), hessian (d, d)) -- the Hessian is the same for every row.
    """
    e = np.asarray(x, float) - np.asarray(x_ref, float)
    Qe = e @ Q.T
    return np.einsum("nd,nd->n", e, Qe), 2.0 * Qe, 2.0 * np.asarray(Q, float)


def nearest_on_path(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Foot of the perpendicular from each point to a polyline (the paper's x_n, used in plots).

    Parameters
    ----------
    points: (m, d) query positions, m. path: (n, d) polyline vertices, m.

    Returns
    -------
    (m, d) nearest points on the polyline.
    """
    a = path[:-1][None]
    ab = (path[1:] - path[:-1])[None]
    ap = points[:, None, :] - a
    denom = np.maximum(np.einsum("mnd,mnd->mn", ab, ab), 1e-18)
    s = np.clip(np.einsum("mnd,mnd->mn", ap, ab) / denom, 0.0, 1.0)
    foot = a + s[..., None] * ab
    d2 = np.einsum("mnd,mnd->mn", points[:, None, :] - foot, points[:, None, :] - foot)
    idx = np.argmin(d2, axis=1)
    return foot[np.arange(points.shape[0]), idx]
