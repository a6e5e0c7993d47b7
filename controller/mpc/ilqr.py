"""Box-constrained iLQR for the double-integrator MPC, compiled with numba.

Riccati backward pass with a small box QP per stage (the acceleration limits and the
state-dependent bounds that keep velocity and workspace limits), clamped forward rollouts with a
backtracking line search, and Levenberg-Marquardt regularisation. Hard limits hold by
construction: every rollout clamps each action to the bounds computed from its own state (see
:func:`action_bounds`), so the returned plan is feasible whatever the iteration count.

Arrays: ``X`` (H+1, 2d) states [p, v]; ``U`` (H, d) accelerations; ``ref_p``, ``ref_v`` (H+1, d)
the nominal positions and velocities at each horizon step (index 0 is now).

Everything here avoids allocating inside loops: per-solve time is dominated by interpreter-free
arithmetic on 3x3 and 6x6 blocks. Note on numba's on-disk cache: it is keyed on each function's
own source file, so after editing :mod:`wary.controller.problem.reward` during development, delete the
``*.nbi``/``*.nbc`` files (``make clean-cache``).

Constant arguments between kernels go as ``np.int64(...)`` and ``np.bool_(...)``: a bare constant
is typed as its literal value, and numba compiles the callee, and all it calls, once per value (the
stage cost three times, once per ``parts``), which made the first solve's compile far longer for a
branch the running code takes in a nanosecond.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from wary.controller.problem.reward import PARTS_HESSIANS, PARTS_VALUE, SHAFT_FLAG, obstacle_term_parts
from wary.controller.problem.shaft import shaft_term_parts

STAGE_WORK = 11  # (d, d) slabs of stage_cost's work buffer: 4 of its own, 7 for a shaft term (d = 3)


@njit(cache=True, nogil=True)
def action_bounds(p, v, acc, vel, lower, upper, dt, lb, ub):
    """Per-axis interval of accelerations that keeps every hard limit, now and in the future.

    Besides ``|a| <= acc`` and ``|v'| <= vel`` it keeps the next state *viable*: braking at full
    acceleration from ``(p', v')`` stops inside the workspace, ``p' + v'|v'|/(2 acc) + acc dt^2/2
    <= upper`` (and the mirror image for ``lower``). That quantity is invariant under full
    braking in the exact discretisation, so a viable state always has a feasible next action.

    Parameters
    ----------
    p, v: (d,) position (m) and velocity (m/s). acc, vel: (d,) limits. lower, upper: (d,) box, m.
    dt: step, s. lb, ub: (d,) outputs, m/s^2.
    """
    jac = np.empty((0, 2))
    action_bounds_jac(p, v, acc, vel, lower, upper, dt, lb, ub, np.bool_(False), jac, jac)


@njit(cache=True, nogil=True)
def _wall_bound(x, w, acc, dt):
    """Bound on u = v' from a wall at signed distance, in a frame where the wall is above.

    ``x`` and ``w`` are the position and velocity mirrored so that the wall is at 0 above them.
    Returns (u_max, du/dx, du/dw).
    """
    marg = 0.5 * acc * dt * dt
    c0 = x + 0.5 * dt * w + marg
    if c0 <= 0.0:
        root = np.sqrt(0.25 * dt * dt - 2.0 * c0 / acc)
        u = acc * (-0.5 * dt + root)
        du_dc = -1.0 / root
        return u, du_dc, du_dc * 0.5 * dt
    lin = -2.0 * x / dt - w
    if lin < 0.0:
        return lin, -2.0 / dt, -1.0
    return 0.0, 0.0, 0.0


@njit(cache=True, nogil=True)
def action_bounds_jac(p, v, acc, vel, lower, upper, dt, lb, ub, want, jlb, jub):
    """:func:`action_bounds`, and with ``want`` the derivatives of each binding bound.

    ``jlb[i] = (d lb_i / d p_i, d lb_i / d v_i)`` and likewise ``jub`` (d, 2): the sensitivity
    analysis needs them, because a control held at a state-dependent bound moves with the state.
    """
    d = p.shape[0]
    for i in range(d):
        # Acceleration and velocity first: they can always be met together unless the state is
        # already faster than one step of braking can fix.
        lo = -acc[i]
        hi = acc[i]
        dlo_v = 0.0
        dhi_v = 0.0
        c = (-vel[i] - v[i]) / dt
        if c > lo:
            lo = c
            dlo_v = -1.0 / dt
        c = (vel[i] - v[i]) / dt
        if c < hi:
            hi = c
            dhi_v = -1.0 / dt
        dlo_p = 0.0
        dhi_p = 0.0
        if lo > hi:
            # Too fast: brake as hard as allowed.
            lo = -acc[i] if v[i] > 0.0 else acc[i]
            hi = lo
            dlo_v = dhi_v = 0.0
        else:
            # Walls: the upper one mirrored so that it sits at 0 above the state.
            u, du_x, du_w = _wall_bound(p[i] - upper[i], v[i], acc[i], dt)
            w_hi = (u - v[i]) / dt
            w_hi_p = du_x / dt
            w_hi_v = (du_w - 1.0) / dt
            # lower wall: x = lower - p, w = -v, and the bound on v' is -u
            u, du_x, du_w = _wall_bound(lower[i] - p[i], -v[i], acc[i], dt)
            w_lo = (-u - v[i]) / dt
            w_lo_p = du_x / dt
            w_lo_v = (du_w - 1.0) / dt
            if w_lo > hi:
                # Not viable (started outside the box or heading out too fast): do the most the
                # acceleration and velocity limits allow toward the box.
                lo = hi
                dlo_v = dhi_v
            elif w_hi < lo:
                hi = lo
                dhi_v = dlo_v
            else:
                if w_hi < hi:
                    hi = w_hi
                    dhi_p = w_hi_p
                    dhi_v = w_hi_v
                if w_lo > lo:
                    lo = w_lo
                    dlo_p = w_lo_p
                    dlo_v = w_lo_v
                if lo > hi:
                    # both walls bind (a box narrower than the braking margins): split the difference
                    mid = 0.5 * (lo + hi)
                    lo = mid
                    hi = mid
                    dlo_p = dlo_v = dhi_p = dhi_v = 0.0
        lb[i] = lo
        ub[i] = hi
        if want:
            jlb[i, 0] = dlo_p
            jlb[i, 1] = dlo_v
            jub[i, 0] = dhi_p
            jub[i, 1] = dhi_v


@njit(cache=True, nogil=True)
def step_state(s, a, dt, out):
    """Exact double-integrator step: ``p' = p + dt v + dt^2 a / 2``, ``v' = v + dt a``."""
    d = a.shape[0]
    for i in range(d):
        out[i] = s[i] + dt * s[d + i] + 0.5 * dt * dt * a[i]
        out[d + i] = s[d + i] + dt * a[i]


@njit(cache=True, nogil=True)
def stage_cost(s, h, ref_p, ref_v, Q, Qv, kind, weight, prec, margin, anchors, qg, qH, fade,
               parts, lx, lxx, wv, wm):
    """State cost at horizon step ``h``, and the derivatives ``parts`` asks for.

    ``parts`` (:data:`~wary.controller.problem.reward.PARTS_VALUE`, ``PARTS_GRADIENT``,
    ``PARTS_HESSIANS``): the value alone (a rollout), also the gradient ``lx`` (2d,) (L-BFGS), also
    the Hessian ``lxx`` (2d, 2d) (the Riccati pass): exact where the position block stays positive
    definite, else the per-term PSD surrogates. Every obstacle term is weighted by ``fade[h]`` (the
    arrival fade, (H+1,)). ``wv`` (3, d) and ``wm`` (STAGE_WORK, d, d) are work buffers. A term whose
    kind has :data:`~wary.controller.problem.reward.SHAFT_FLAG` (3-D) is evaluated on the instrument's
    shaft point nearest its anchor (:func:`~wary.controller.problem.shaft.shaft_term_parts`).
    """
    d = ref_p.shape[1]
    grad = parts != PARTS_VALUE
    hess = parts == PARTS_HESSIANS
    c = 0.0
    if grad:
        lx[:] = 0.0
    if hess:
        lxx[:, :] = 0.0
    for i in range(d):
        ei = s[i] - ref_p[h, i]
        wi = s[d + i] - ref_v[h, i]
        for j in range(d):
            ej = s[j] - ref_p[h, j]
            wj = s[d + j] - ref_v[h, j]
            c += ei * Q[i, j] * ej + wi * Qv[i, j] * wj
            if grad:
                lx[i] += 2.0 * Q[i, j] * ej
                lx[d + i] += 2.0 * Qv[i, j] * wj
            if hess:
                lxx[i, j] = 2.0 * Q[i, j]
                lxx[d + i, d + j] = 2.0 * Qv[i, j]
    n_obs = kind.shape[0]
    a = fade[h]
    if a <= 0.0:
        n_obs = 0  # faded out: the tracking terms alone
    f = wv[0]
    g = wv[1]
    pf = wv[2]
    He = wm[0]
    Hp = wm[1]
    psd = wm[2]  # the position block with every term's PSD surrogate, in case the exact one is not PD
    if hess:
        for i in range(d):
            for j in range(d):
                psd[i, j] = 2.0 * Q[i, j]
    for o in range(n_obs):
        for i in range(d):
            f[i] = s[i] - anchors[h, o, i]
            g[i] = 0.0
            if hess:
                for j in range(d):
                    He[i, j] = 0.0
                    Hp[i, j] = 0.0
        if kind[o] >= SHAFT_FLAG:  # at the shaft's point nearest the anchor (3-D; problem/shaft.py)
            c += a * shaft_term_parts(kind, weight, prec, margin, qg, qH, o, h, s[:3], anchors[h, o], parts,
                                      g, He, Hp, wm[4:])
        else:
            c += a * obstacle_term_parts(kind, weight, prec, margin, qg, qH, o, h, f, parts, g, He, Hp, pf)
        if grad:
            for i in range(d):
                lx[i] += a * g[i]
        if hess:
            for i in range(d):
                for j in range(d):
                    lxx[i, j] += a * He[i, j]
                    psd[i, j] += a * Hp[i, j]
    if hess and n_obs > 0 and not _is_pd(lxx, d, wm[3]):
        # The exact position Hessian (tracking plus obstacle curvature) converges fastest where it
        # is positive definite; where an obstacle's negative curvature wins, fall back to the
        # per-term PSD surrogates.
        for i in range(d):
            for j in range(d):
                lxx[i, j] = psd[i, j]
    return c


@njit(cache=True, nogil=True)
def stage_work(d):
    """Work buffers of :func:`stage_cost` for dimension ``d``: (3, d) and (STAGE_WORK, d, d)."""
    return np.zeros((3, d)), np.zeros((STAGE_WORK, d, d))


@njit(cache=True, nogil=True)
def _is_pd(M, m, work):
    """True if the leading m x m block of M is positive definite (Cholesky into ``work``)."""
    return cholesky_into(M, m, work, 1e-12)


@njit(cache=True, nogil=True)
def cholesky_into(M, m, L, rel_tol):
    """Lower Cholesky factor of the leading m x m block of M into L (L may be M itself).

    Returns False as soon as a pivot falls to ``rel_tol (1 + |M_jj|)`` or below (not positive
    definite).
    """
    for j in range(m):
        acc = M[j, j]
        for k in range(j):
            acc -= L[j, k] * L[j, k]
        if acc <= rel_tol * (1.0 + abs(M[j, j])):
            return False
        L[j, j] = np.sqrt(acc)
        for i in range(j + 1, m):
            acc = M[i, j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            L[i, j] = acc / L[j, j]
    return True


@njit(cache=True, nogil=True)
def rollout(s0, K, k, Xref, Uref, alpha, dt, acc, vel, lower, upper,
            ref_p, ref_v, Q, Qv, Ra, kind, weight, prec, margin, anchors, qg, qH, fade,
            X_out, U_out, use_feedback, work_d, work_m):
    """Clamped rollout ``a_h = clamp(Uref_h + alpha k_h + K_h (s_h - Xref_h))``; returns its cost.

    With ``use_feedback`` False it only clamps and rolls out ``Uref``. ``work_d`` (5, d) and
    ``work_m`` (STAGE_WORK, d, d) are work buffers.
    """
    H, d = U_out.shape
    n = 2 * d
    lb = work_d[0]
    ub = work_d[1]
    wv = work_d[2:]
    X_out[0, :] = s0
    J = 0.0
    for h in range(H):
        s = X_out[h]
        # without derivatives: work_m[0] stands in for the Jacobian outputs, which are not touched
        action_bounds_jac(s[:d], s[d:], acc, vel, lower, upper, dt, lb, ub, np.bool_(False), work_m[0], work_m[0])
        for i in range(d):
            ai = Uref[h, i]
            if use_feedback:
                ai += alpha * k[h, i]
                for j in range(n):
                    ai += K[h, i, j] * (s[j] - Xref[h, j])
            ai = min(max(ai, lb[i]), ub[i])
            U_out[h, i] = ai
        for i in range(d):
            for j in range(d):
                J += U_out[h, i] * Ra[i, j] * U_out[h, j]
        step_state(s, U_out[h], dt, X_out[h + 1])
        J += stage_cost(X_out[h + 1], h + 1, ref_p, ref_v, Q, Qv, kind, weight, prec, margin,
                        anchors, qg, qH, fade, np.int64(PARTS_VALUE), lb, work_m[0], wv, work_m)
    return J


@njit(cache=True, nogil=True)
def chol_solve_inplace(Hm, m, rhs, ncols):
    """Solve ``Hm[:m,:m] Y = rhs[:m,:ncols]`` in place by Cholesky; False if not positive definite."""
    if not cholesky_into(Hm, m, Hm, 0.0):
        return False
    for c in range(ncols):
        for i in range(m):
            acc = rhs[i, c]
            for k in range(i):
                acc -= Hm[i, k] * rhs[k, c]
            rhs[i, c] = acc / Hm[i, i]
        for i in range(m - 1, -1, -1):
            acc = rhs[i, c]
            for k in range(i + 1, m):
                acc -= Hm[k, i] * rhs[k, c]
            rhs[i, c] = acc / Hm[i, i]
    return True


@njit(cache=True, nogil=True)
def box_qp(Huu, g, lo, hi, x, free, Hf, rhs):
    """Minimise ``x^T Huu x / 2 + g^T x`` on the box [lo, hi] by projected Newton; x is the start.

    Fills ``free`` (True where no bound is active) and returns False if ``Huu`` restricted to the
    free set is not positive definite. ``Hf`` (d, d) and ``rhs`` (d, 2d+1) are work buffers.
    """
    m = g.shape[0]
    for i in range(m):
        x[i] = min(max(x[i], lo[i]), hi[i])
    for _ in range(20):
        n_free = 0
        gnorm = 0.0
        for i in range(m):
            gi = g[i]
            for j in range(m):
                gi += Huu[i, j] * x[j]
            free[i] = not ((x[i] <= lo[i] and gi > 0.0) or (x[i] >= hi[i] and gi < 0.0))
            if free[i]:
                rhs[n_free, 0] = gi
                gnorm += gi * gi
                n_free += 1
        if n_free == 0 or gnorm < 1e-24:
            break
        a = 0
        for i in range(m):
            if free[i]:
                b = 0
                for j in range(m):
                    if free[j]:
                        Hf[a, b] = Huu[i, j]
                        b += 1
                a += 1
        if not chol_solve_inplace(Hf, n_free, rhs, np.int64(1)):
            return False
        # Newton step on the free set, projected; a few halvings keep the objective decreasing.
        f0 = 0.0
        for i in range(m):
            f0 += g[i] * x[i]
            for j in range(m):
                f0 += 0.5 * x[i] * Huu[i, j] * x[j]
        t = 1.0
        moved = 0.0
        for _ls in range(12):
            f1 = 0.0
            a = 0
            for i in range(m):
                xi = x[i]
                if free[i]:
                    xi = min(max(x[i] - t * rhs[a, 0], lo[i]), hi[i])
                    a += 1
                Hf[i, 0] = xi  # reuse the first column as the trial point
            for i in range(m):
                f1 += g[i] * Hf[i, 0]
                for j in range(m):
                    f1 += 0.5 * Hf[i, 0] * Huu[i, j] * Hf[j, 0]
            if f1 <= f0:
                break
            t *= 0.5
        for i in range(m):
            moved = max(moved, abs(Hf[i, 0] - x[i]))
            x[i] = Hf[i, 0]
        if moved < 1e-13:
            break
    for i in range(m):
        gi = g[i]
        for j in range(m):
            gi += Huu[i, j] * x[j]
        free[i] = not ((x[i] <= lo[i] and gi > 0.0) or (x[i] >= hi[i] and gi < 0.0))
    return True


@njit(cache=True, nogil=True)
def feedback_gains(Quu, Qux, Qextra, free, shift, Kh, kextra, Hf, rhs):
    """Gains of the free controls given the rows of ``Kh`` already set for the active ones.

    Active components follow their bound (``Kh[i] = G_i``, set by the caller); the free ones
    minimise the stage Q-function given that, ``K_F = -Quu_FF^-1 (Qux_F + Quu_FA G_A)``, and
    ``kextra_F = -Quu_FF^-1 Qextra_F`` for any extra right-hand sides (d, m). ``shift`` is added to
    the diagonal of Quu_FF. Returns False if Quu_FF is not positive definite.
    """
    d, n = Qux.shape
    m = Qextra.shape[1]
    nf = 0
    for i in range(d):
        if free[i]:
            nf += 1
    if nf == 0:
        return True
    a = 0
    for i in range(d):
        if free[i]:
            b = 0
            for j in range(d):
                if free[j]:
                    Hf[a, b] = Quu[i, j] + (shift if i == j else 0.0)
                    b += 1
            for c in range(n):
                acc_c = Qux[i, c]
                for j in range(d):
                    if not free[j]:
                        acc_c += Quu[i, j] * Kh[j, c]
                rhs[a, c] = acc_c
            for c in range(m):
                rhs[a, n + c] = Qextra[i, c]
            a += 1
    if not chol_solve_inplace(Hf, nf, rhs, n + m):
        return False
    a = 0
    for i in range(d):
        if free[i]:
            for c in range(n):
                Kh[i, c] = -rhs[a, c]
            for c in range(m):
                kextra[i, c] = -rhs[a, n + c]
            a += 1
    return True


@njit(cache=True, nogil=True)
def q_blocks(lxx, Vxx, Ra, dt, mu, VA, Qxx, Qux, Quu):
    """Second-order blocks of the stage Q-function for the double integrator.

    ``Qxx = lxx + A^T Vxx A``, ``Qux = B^T Vxx A``, ``Quu = 2 Ra + B^T Vxx B + mu I`` with
    ``A = [[I, dt I], [0, I]]`` and ``B = [[dt^2/2 I], [dt I]]`` written out (no small matmuls).
    ``VA`` (2d, 2d) is a work buffer that receives ``Vxx A``.
    """
    d = Ra.shape[0]
    n = 2 * d
    h2 = 0.5 * dt * dt
    for r in range(n):
        for c in range(n):
            VA[r, c] = Vxx[r, c] if c < d else dt * Vxx[r, c - d] + Vxx[r, c]
    for r in range(n):
        for c in range(n):
            Qxx[r, c] = lxx[r, c] + (VA[r, c] if r < d else dt * VA[r - d, c] + VA[r, c])
    for i in range(d):
        for c in range(n):
            Qux[i, c] = h2 * VA[i, c] + dt * VA[d + i, c]
        for j in range(d):
            # (Vxx B)[r, j] = h2 Vxx[r, j] + dt Vxx[r, d + j]
            vb_i = h2 * Vxx[i, j] + dt * Vxx[i, d + j]
            vb_di = h2 * Vxx[d + i, j] + dt * Vxx[d + i, d + j]
            Quu[i, j] = 2.0 * Ra[i, j] + h2 * vb_i + dt * vb_di
        Quu[i, i] += mu


@njit(cache=True, nogil=True)
def at_times(M, dt, out):
    """``out = A^T M`` for M (2d, m): rows r < d copy, rows r >= d get ``dt M[r-d] + M[r]``."""
    n, m = M.shape
    d = n // 2
    for r in range(n):
        for c in range(m):
            out[r, c] = M[r, c] if r < d else dt * M[r - d, c] + M[r, c]


@njit(cache=True, nogil=True)
def bt_times(M, dt, out):
    """``out = B^T M`` (d, m) for M (2d, m)."""
    n, m = M.shape
    d = n // 2
    for i in range(d):
        for c in range(m):
            out[i, c] = 0.5 * dt * dt * M[i, c] + dt * M[d + i, c]


@njit(cache=True, nogil=True)
def value_update(Qxx, Qux, Quu, K, Vxx):
    """``Vxx = Qxx + K^T Quu K + K^T Qux + Qux^T K``, symmetrised; K (d, 2d)."""
    d, n = Qux.shape
    for r in range(n):
        for c in range(r, n):
            acc_rc = Qxx[r, c]
            for i in range(d):
                qkc = 0.0
                for j in range(d):
                    qkc += Quu[i, j] * K[j, c]
                acc_rc += K[i, r] * (qkc + Qux[i, c]) + Qux[i, r] * K[i, c]
            Vxx[r, c] = acc_rc
    for r in range(n):
        for c in range(r):
            Vxx[r, c] = Vxx[c, r]


@njit(cache=True, nogil=True)
def value_linear(Qx, Qu, Qux, Quu, K, k, Vx):
    """``Vx = Qx + K^T (Quu k + Qu) + Qux^T k`` column by column; Qx, Vx (2d, m), Qu, k (d, m)."""
    d, n = Qux.shape
    m = Qx.shape[1]
    for c in range(m):
        for r in range(n):
            acc_r = Qx[r, c]
            for i in range(d):
                qk = Qu[i, c]
                for j in range(d):
                    qk += Quu[i, j] * k[j, c]
                acc_r += K[i, r] * qk + Qux[i, r] * k[i, c]
            Vx[r, c] = acc_r


@njit(cache=True, nogil=True)
def backward_pass(X, U, dt, acc, vel, lower, upper, ref_p, ref_v, Q, Qv, Ra,
                  kind, weight, prec, margin, anchors, qg, qH, fade, mu, K, kff, work, work_m):
    """Riccati recursion with a box QP per stage; fills K (H, d, 2d) and kff (H, d).

    ``work`` (5, d) and ``work_m`` (STAGE_WORK, d, d) are work buffers.

    Returns (ok, dV1, dV2): ok is False if a stage Hessian is not positive definite.
    """
    H, d = U.shape
    n = 2 * d
    lx = np.empty(n)
    lxx = np.empty((n, n))
    Vx = np.empty(n)
    Vxx = np.empty((n, n))
    Qx = np.empty(n)
    Qu = np.empty(d)
    Qxx = np.empty((n, n))
    Qux = np.empty((d, n))
    Quu = np.empty((d, d))
    VA = np.empty((n, n))
    lb = np.empty(d)
    ub = np.empty(d)
    dlo = np.empty(d)
    dhi = np.empty(d)
    du = np.empty(d)
    free = np.empty(d, np.bool_)
    Hf = np.empty((d, d))
    rhs = np.empty((d, n + 1))
    jlb = np.zeros((d, 2))
    jub = np.zeros((d, 2))
    no_extra = np.zeros((d, 0))
    wv = work[2:]
    stage_cost(X[H], H, ref_p, ref_v, Q, Qv, kind, weight, prec, margin, anchors, qg, qH, fade,
               np.int64(PARTS_HESSIANS), Vx, Vxx, wv, work_m)
    dV1 = 0.0
    dV2 = 0.0
    for h in range(H - 1, -1, -1):
        if h > 0:
            stage_cost(X[h], h, ref_p, ref_v, Q, Qv, kind, weight, prec, margin, anchors, qg, qH, fade,
                       np.int64(PARTS_HESSIANS), lx, lxx, wv, work_m)
        else:
            lx[:] = 0.0
            lxx[:, :] = 0.0
        for i in range(d):
            Qx[i] = lx[i] + Vx[i]
            Qx[d + i] = lx[d + i] + dt * Vx[i] + Vx[d + i]
            Qu[i] = 0.5 * dt * dt * Vx[i] + dt * Vx[d + i]
            for j in range(d):
                Qu[i] += 2.0 * Ra[i, j] * U[h, j]
        q_blocks(lxx, Vxx, Ra, dt, mu, VA, Qxx, Qux, Quu)
        action_bounds_jac(X[h, :d], X[h, d:], acc, vel, lower, upper, dt, lb, ub, np.bool_(True), jlb, jub)
        for i in range(d):
            dlo[i] = lb[i] - U[h, i]
            dhi[i] = ub[i] - U[h, i]
            du[i] = 0.0
        if not box_qp(Quu, Qu, dlo, dhi, du, free, Hf, rhs):
            return False, 0.0, 0.0
        for i in range(d):
            kff[h, i] = du[i]
            for c in range(n):
                K[h, i, c] = 0.0
            if not free[i]:
                # A control held at a state-dependent bound moves with the state (velocity and
                # workspace bounds); modelling that keeps the forward pass consistent.
                jrow = jlb if du[i] <= dlo[i] else jub
                K[h, i, i] = jrow[i, 0]
                K[h, i, d + i] = jrow[i, 1]
        if not feedback_gains(Quu, Qux, no_extra, free, 0.0, K[h], no_extra, Hf, rhs):
            return False, 0.0, 0.0
        Kh = K[h]
        for i in range(d):
            qk = 0.0
            for j in range(d):
                qk += Quu[i, j] * du[j]
            dV1 += du[i] * Qu[i]
            dV2 += 0.5 * du[i] * qk
        value_linear(Qx.reshape((n, 1)), Qu.reshape((d, 1)), Qux, Quu, Kh, du.reshape((d, 1)), Vx.reshape((n, 1)))
        value_update(Qxx, Qux, Quu, Kh, Vxx)
    return True, dV1, dV2


@njit(cache=True, nogil=True)
def ilqr_solve(s0, U0, dt, acc, vel, lower, upper, ref_p, ref_v, Q, Qv, Ra,
               kind, weight, prec, margin, anchors, qg, qH, fade, max_iter, tol, X, U, K, kff):
    """Solve the MPC from state ``s0`` (2d,) with warm start ``U0`` (H, d); ``fade`` (H+1,) weights
    the obstacle terms at each step.

    Writes the plan into X (H+1, 2d) and U (H, d), the last feedback gains into K (H, d, 2d) and
    feed-forward terms into kff (H, d). Returns (cost, iterations).
    """
    d = U0.shape[1]
    Xn = np.zeros_like(X)
    Un = np.zeros_like(U)
    work = np.zeros((5, d))
    work_m = np.zeros((STAGE_WORK, d, d))
    X[:, :] = 0.0
    J = rollout(s0, K, kff, X, U0, 0.0, dt, acc, vel, lower, upper, ref_p, ref_v,
                Q, Qv, Ra, kind, weight, prec, margin, anchors, qg, qH, fade, X, U, np.bool_(False), work, work_m)
    mu = 0.0
    failures = 0
    it = 0
    while it < max_iter:
        it += 1
        ok, dV1, dV2 = backward_pass(X, U, dt, acc, vel, lower, upper, ref_p, ref_v, Q, Qv, Ra,
                                     kind, weight, prec, margin, anchors, qg, qH, fade, mu, K, kff, work, work_m)
        if not ok:
            mu = max(mu * 10.0, 1e-6)
            continue
        if -dV1 < tol * (1.0 + abs(J)):
            break
        accepted = False
        alpha = 1.0
        Jn = J
        for _ls in range(8):
            Jn = rollout(s0, K, kff, X, U, alpha, dt, acc, vel, lower, upper, ref_p, ref_v,
                         Q, Qv, Ra, kind, weight, prec, margin, anchors, qg, qH, fade, Xn, Un, np.bool_(True),
                         work, work_m)
            expected = -(alpha * dV1 + alpha * alpha * dV2)
            if Jn < J and (J - Jn) >= 1e-4 * expected:
                accepted = True
                break
            alpha *= 0.5
        if accepted:
            improvement = J - Jn
            J = Jn
            X[:, :] = Xn
            U[:, :] = Un
            failures = 0
            mu = mu * 0.1 if mu > 1e-8 else 0.0
            if improvement < tol * (1.0 + abs(J)):
                break
        else:
            # The local model promises a decrease the true cost does not give: regularise once
            # more, then accept the current plan (it is feasible by construction).
            failures += 1
            if failures >= 2:
                break
            mu = max(mu * 10.0, 1e-6)
    return J, it
