"""Reward terms: gradients against finite differences, PSD Hessians, exact Hessians, parameter derivatives."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from wary.controller.problem.reward import (
    KIND_GAUSSIAN,
    KIND_KEEPOUT,
    KIND_QUADRATIC,
    PARTS_GRADIENT,
    PARTS_HESSIANS,
    PARTS_VALUE,
    gaussian_grad_param_derivative,
    gaussian_term,
    keepout_term,
    obstacle_term_h,
    obstacle_term_parts,
    tracking_term,
)

coords = st.floats(-0.08, 0.08, allow_nan=False)


def _spd(dim, seed):
    rng = np.random.default_rng(seed)
    L = np.tril(rng.normal(0, 0.3, (dim, dim)))
    np.fill_diagonal(L, rng.uniform(0.008, 0.04, dim))
    L = np.diag(np.diag(L)) + np.tril(L, -1) * np.diag(L)[:, None]
    return np.linalg.inv(L @ L.T)


def _fd_grad(fun, f, eps=1e-7):
    g = np.zeros_like(f)
    for i in range(f.size):
        e = np.zeros_like(f)
        e[i] = eps
        g[i] = (fun(f + e) - fun(f - e)) / (2 * eps)
    return g


@given(st.integers(2, 3), st.integers(0, 10**6), st.floats(-50, 200), arrays(float, 3, elements=coords))
def test_gaussian_gradient_and_psd_hessian(dim, seed, weight, f3):
    f = f3[:dim]
    P = _spd(dim, seed)
    c, g, H = gaussian_term(f[None], weight, P)
    fd = _fd_grad(lambda y: gaussian_term(y[None], weight, P)[0][0], f)
    assert np.allclose(g[0], fd, rtol=1e-5, atol=1e-6 * max(1.0, abs(weight)) * np.abs(P).max() * 0.1)
    assert np.isclose(c[0], weight * np.exp(-f @ P @ f))
    assert np.linalg.eigvalsh(H[0]).min() >= -1e-9 * max(1.0, np.abs(H[0]).max())


@given(st.integers(2, 3), st.integers(0, 10**6), st.floats(1, 200), arrays(float, 3, elements=coords))
def test_gaussian_exact_hessian_and_param_derivative(dim, seed, weight, f3):
    f = f3[:dim]
    P = _spd(dim, seed)

    def grad(y, Pm=P, w=weight):
        g = np.zeros(dim)
        obstacle_term_h(KIND_GAUSSIAN, w, Pm, 0.0, y, np.zeros(dim), np.zeros((dim, dim)), g, np.zeros((dim, dim)),
                        True)
        return g

    H = np.zeros((dim, dim))
    obstacle_term_h(KIND_GAUSSIAN, weight, P, 0.0, f, np.zeros(dim), np.zeros((dim, dim)), np.zeros(dim), H, True)
    eps = 1e-7
    fd = np.column_stack([(grad(f + eps * e) - grad(f - eps * e)) / (2 * eps) for e in np.eye(dim)])
    assert np.allclose(H, fd, rtol=1e-4, atol=1e-4 * np.abs(H).max() + 1e-9)
    # derivative of the gradient with respect to log w and to one precision direction
    dP = np.zeros((dim, dim, 2))
    dP[:, :, 1] = np.eye(dim) * P[0, 0]
    out = np.zeros((dim, 2))
    gaussian_grad_param_derivative(weight, P, f, np.array([weight, 0.0]), dP, out)
    assert np.allclose(out[:, 0], grad(f), rtol=1e-9, atol=1e-12)
    fd_p = (grad(f, P + eps * dP[:, :, 1]) - grad(f, P - eps * dP[:, :, 1])) / (2 * eps)
    assert np.allclose(out[:, 1], fd_p, rtol=1e-4, atol=1e-6 * np.abs(out).max() + 1e-9)


@given(st.integers(2, 3), st.floats(0.1, 100), st.floats(0.005, 0.05), arrays(float, 3, elements=coords))
def test_keepout_gradient_and_psd_hessian(dim, weight, margin, f3):
    f = f3[:dim]
    r = np.linalg.norm(f)
    c, g, H = keepout_term(f[None], weight, margin)
    assert np.isclose(c[0], weight * max(0.0, margin - r) ** 2)
    if 1e-6 < abs(r - margin) and r > 1e-6:
        fd = _fd_grad(lambda y: keepout_term(y[None], weight, margin)[0][0], f)
        assert np.allclose(g[0], fd, rtol=1e-5, atol=1e-7)
    assert np.linalg.eigvalsh(H[0]).min() >= -1e-9


def test_tracking_term_gradient():
    rng = np.random.default_rng(3)
    x, xr = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    Q = np.diag([1e4, 2e4, 3e3])
    _, g, H = tracking_term(x, xr, Q)
    for k in range(5):
        fd = _fd_grad(lambda y, k=k: tracking_term(y[None], xr[k : k + 1], Q)[0][0], x[k], eps=1e-6)
        assert np.allclose(g[k], fd, rtol=1e-6)
    assert np.allclose(H, 2 * Q)


def test_attractive_gaussian_pulls_in():
    P = np.eye(2) / 0.02**2
    _, g, H = gaussian_term(np.array([[0.01, 0.0]]), -5.0, P)
    assert g[0, 0] > 0  # cost rises moving away: the descent direction points to the centre
    assert np.linalg.eigvalsh(H[0]).min() > 0


def test_keepout_kind_code_is_distinct():
    assert KIND_GAUSSIAN != KIND_KEEPOUT


@given(st.integers(2, 3), st.integers(0, 10**6), st.sampled_from([-30.0, 40.0]), st.floats(0.005, 0.05),
       arrays(float, 3, elements=coords))
def test_obstacle_term_parts_equals_term_h_for_every_kind(dim, seed, weight, margin, f3):
    # The solver's inner loops use obstacle_term_parts; the IOC's sensitivities obstacle_term_h.
    # They must be the same numbers (value, gradient, exact and PSD Hessian), whatever is asked for.
    f = f3[:dim].copy()
    rng = np.random.default_rng(seed)
    P = _spd(dim, seed)
    A = rng.normal(0, 50.0, (dim, dim))
    kinds = np.array([KIND_GAUSSIAN, KIND_KEEPOUT, KIND_QUADRATIC])
    weights = np.array([weight, abs(weight), 0.0])
    prec = np.stack([P, np.zeros((dim, dim)), np.zeros((dim, dim))])
    margins = np.array([0.0, margin, 0.0])
    qg = np.zeros((2, 3, dim))
    qH = np.zeros((2, 3, dim, dim))
    qg[1, 2] = rng.normal(0, 1.0, dim)
    qH[1, 2] = A @ A.T
    for o in range(3):
        for exact in (True, False):
            g_ref = np.zeros(dim)
            H_ref = np.zeros((dim, dim))
            v_ref = obstacle_term_h(kinds[o], weights[o], prec[o], margins[o], f, qg[1, o], qH[1, o], g_ref, H_ref,
                                    exact)
            for parts in (PARTS_VALUE, PARTS_GRADIENT, PARTS_HESSIANS):
                g = np.zeros(dim)
                He = np.zeros((dim, dim))
                Hp = np.zeros((dim, dim))
                v = obstacle_term_parts(kinds, weights, prec, margins, qg, qH, o, 1, f, parts, g, He, Hp,
                                        np.zeros(dim))
                assert v == v_ref
                assert np.array_equal(g, g_ref if parts != PARTS_VALUE else np.zeros(dim))
                want_H = H_ref if parts == PARTS_HESSIANS else np.zeros((dim, dim))
                assert np.allclose(He if exact else Hp, want_H, rtol=1e-12, atol=1e-12 * (1 + np.abs(H_ref).max()))
