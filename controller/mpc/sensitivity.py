"""Implicit differentiation of a converged MPC plan: how its first action moves with the current
state and with the reward parameters.

At a local optimum with its active bounds held fixed, the plan satisfies ``grad_U J = 0`` on the
free components; differentiating that condition gives a linear-quadratic problem whose Riccati
solution yields ``du_0/ds_0`` (a feedback gain) and ``du_0/dtheta`` (one feed-forward column per
parameter). The recursion uses the exact stage Hessians (not the PSD surrogate the solver
iterates with), since the derivative of the optimum depends on the true curvature.

Parameter derivatives are passed as arrays: ``dQ`` (d, d, P) = dQ/dtheta, ``dW`` (n_obs, P) =
dw_o/dtheta and ``dP`` (n_obs, d, d, P) = dP_o/dtheta for each obstacle o.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from wary.controller.mpc.ilqr import (
    action_bounds_jac,
    at_times,
    bt_times,
    feedback_gains,
    q_blocks,
    value_linear,
    value_update,
)
from wary.controller.problem.reward import (
    KIND_GAUSSIAN,
    KIND_KEEPOUT,
    KIND_MASK,
    SHAFT_FLAG,
    gaussian_grad_param_derivative,
    obstacle_term_h,
)
from wary.controller.problem.shaft import shaft_point


@njit(cache=True, nogil=True, inline="always")
def _q_curvature(x, an, g, i, j):
    """``sum_k g_k d2 q_k / dx_i dx_j`` for the shaft point ``q = (a . x) x / (x . x)`` nearest ``a`` (inside
    the shaft, 0 < t* < 1); ``g`` (3,) the term's gradient in ``q``."""
    s = an[0] * x[0] + an[1] * x[1] + an[2] * x[2]
    n = x[0] * x[0] + x[1] * x[1] + x[2] * x[2]
    out = 0.0
    for k in range(3):
        dki = 1.0 if k == i else 0.0
        dkj = 1.0 if k == j else 0.0
        dij = 1.0 if i == j else 0.0
        d2 = (an[i] * dkj + an[j] * dki) / n - 2.0 * (an[i] * x[k] + s * dki) * x[j] / (n * n) \
            - 2.0 * (an[j] * x[k] * x[i] + s * dkj * x[i] + s * x[k] * dij) / (n * n) \
            + 8.0 * s * x[k] * x[i] * x[j] / (n * n * n)
        out += g[k] * d2
    return out


@njit(cache=True, nogil=True)
def stage_exact(s, h, ref_p, Q, Qv, kind, weight, prec, margin, anchors, fade, dQ, dW, dP, lxx, lxt):
    """Exact state Hessian lxx (2d, 2d) and parameter derivative of the gradient lxt (2d, P) at step h.

    Obstacle terms are weighted by ``fade[h]``, as in the solver's stage cost.
    """
    d = ref_p.shape[1]
    n_par = dQ.shape[2]
    lxx[:, :] = 0.0
    lxt[:, :] = 0.0
    for i in range(d):
        for j in range(d):
            lxx[i, j] = 2.0 * Q[i, j]
            lxx[d + i, d + j] = 2.0 * Qv[i, j]
    for p in range(n_par):
        for i in range(d):
            acc = 0.0
            for j in range(d):
                acc += 2.0 * dQ[i, j, p] * (s[j] - ref_p[h, j])
            lxt[i, p] = acc
    f = np.empty(d)
    g = np.zeros(d)
    Hs = np.zeros((d, d))
    gt = np.zeros((d, n_par))
    dummy = np.zeros(d)
    dummy2 = np.zeros((d, d))
    a = fade[h]
    n_obs = kind.shape[0] if a > 0.0 else 0
    q = np.empty(3)
    J = np.empty((3, 3))
    for o in range(n_obs):
        shaft = kind[o] >= SHAFT_FLAG and d == 3
        t_star = 0.0
        if shaft:  # the term at the shaft's point q(x) nearest the anchor: chain rule through J = dq/dx
            t_star = shaft_point(s[:3], anchors[h, o], q, J)
            for i in range(d):
                f[i] = q[i] - anchors[h, o, i]
        else:
            for i in range(d):
                f[i] = s[i] - anchors[h, o, i]
        g[:] = 0.0
        Hs[:, :] = 0.0
        base = kind[o] & KIND_MASK
        obstacle_term_h(base, weight[o], prec[o], margin[o], f, dummy, dummy2, g, Hs, True)
        gt[:, :] = 0.0
        if base == KIND_GAUSSIAN:
            gaussian_grad_param_derivative(weight[o], prec[o], f, dW[o], dP[o], gt)
        elif base == KIND_KEEPOUT and weight[o] != 0.0:
            for p in range(n_par):
                for i in range(d):
                    gt[i, p] = g[i] * dW[o, p] / weight[o]
        if shaft:  # J^T Hs J plus g . d2q/dx2 (the exact Hessian: q curves inside the shaft), and J^T gt
            for i in range(3):
                for j in range(3):
                    acc = 0.0
                    for k in range(3):
                        for m in range(3):
                            acc += J[k, i] * Hs[k, m] * J[m, j]
                    if 0.0 < t_star < 1.0:
                        acc += _q_curvature(s[:3], anchors[h, o], g, i, j)
                    lxx[i, j] += a * acc
                for p in range(n_par):
                    acc = 0.0
                    for k in range(3):
                        acc += J[k, i] * gt[k, p]
                    lxt[i, p] += a * acc
            continue
        for i in range(d):
            for j in range(d):
                lxx[i, j] += a * Hs[i, j]
            for p in range(n_par):
                lxt[i, p] += a * gt[i, p]


@njit(cache=True, nogil=True)
def plan_sensitivity(X, U, dt, acc, vel, lower, upper, ref_p, Q, Qv, Ra, kind, weight, prec,
                     margin, anchors, fade, dQ, dW, dP, K0, k0):
    """Fill ``K0`` (d, 2d) = du_0/ds_0 and ``k0`` (d, P) = du_0/dtheta for the plan X (H+1, 2d), U (H, d).

    Components at an active bound are held fixed (their derivative is taken as zero). Where the
    exact reduced Hessian is not positive definite (the plan is not a strict local minimum) a
    small Levenberg-Marquardt shift keeps the solve defined.
    """
    H, d = U.shape
    n = 2 * d
    n_par = dQ.shape[2]
    Vxx = np.empty((n, n))
    Vxt = np.empty((n, n_par))
    lxx = np.empty((n, n))
    lxt = np.empty((n, n_par))
    Qxx = np.empty((n, n))
    Qux = np.empty((d, n))
    Quu = np.empty((d, d))
    Qxt = np.empty((n, n_par))
    Qut = np.empty((d, n_par))
    Kh = np.zeros((d, n))
    kt = np.zeros((d, n_par))
    Hf = np.empty((d, d))
    rhs = np.empty((d, n + n_par))
    lb = np.empty(d)
    ub = np.empty(d)
    free = np.empty(d, np.bool_)
    jlb = np.zeros((d, 2))
    jub = np.zeros((d, 2))
    VA = np.empty((n, n))
    stage_exact(X[H], H, ref_p, Q, Qv, kind, weight, prec, margin, anchors, fade, dQ, dW, dP, Vxx, Vxt)
    for h in range(H - 1, -1, -1):
        if h > 0:
            stage_exact(X[h], h, ref_p, Q, Qv, kind, weight, prec, margin, anchors, fade, dQ, dW, dP, lxx, lxt)
        else:
            lxx[:, :] = 0.0
            lxt[:, :] = 0.0
        q_blocks(lxx, Vxx, Ra, dt, 0.0, VA, Qxx, Qux, Quu)
        at_times(Vxt, dt, Qxt)
        Qxt += lxt
        bt_times(Vxt, dt, Qut)
        action_bounds_jac(X[h, :d], X[h, d:], acc, vel, lower, upper, dt, lb, ub, np.bool_(True), jlb, jub)
        # Active components follow their bound: du_i = G_i ds (G from the bound's derivative).
        nf = 0
        Kh[:, :] = 0.0
        kt[:, :] = 0.0
        for i in range(d):
            span = max(1e-12, 1e-9 * (ub[i] - lb[i]))
            free[i] = (U[h, i] > lb[i] + span) and (U[h, i] < ub[i] - span)
            if free[i]:
                nf += 1
            else:
                jrow = jlb if U[h, i] <= lb[i] + span else jub
                Kh[i, i] = jrow[i, 0]
                Kh[i, d + i] = jrow[i, 1]
        if nf > 0:
            shift = 0.0
            for _attempt in range(12):
                if feedback_gains(Quu, Qux, Qut, free, shift, Kh, kt, Hf, rhs):
                    break
                shift = max(100.0 * shift, 1e-8 * (1.0 + abs(Quu[0, 0])))
        value_update(Qxx, Qux, Quu, Kh, Vxx)
        value_linear(Qxt, Qut, Qux, Quu, Kh, kt, Vxt)
    K0[:, :] = Kh
    k0[:, :] = kt
