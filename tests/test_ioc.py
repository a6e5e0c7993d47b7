"""IOC: parameter scaling, exact Jacobians, and recovery of known parameters to the noise level."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.ndimage import gaussian_filter1d
from wary.controller.ioc.arclength import resample_with_jacobian
from wary.controller.ioc.fit import fit
from wary.controller.ioc.loss import DemoProblem, loss, residuals, simulate
from wary.controller.ioc.params import ParamLayout
from wary.controller.model.types import ClassParams, ControllerSettings
from wary.controller.problem.limits import Limits
from wary.controller.problem.path_frame import path_frames

theta_el = st.floats(-3, 3, allow_nan=False)


@given(st.integers(2, 3), arrays(float, 7, elements=theta_el))
def test_every_theta_gives_positive_definite_matrices(dim, raw):
    layout = ParamLayout(dim, ("c",), learn_q=True)
    theta = np.concatenate([raw[: layout.per_class], np.log([1e3, 2e3, 3e3][:dim])])
    theta[1 : 1 + dim] -= 4.0  # widths around 2 cm
    p = layout.unpack(theta)["c"]
    assert np.linalg.eigvalsh(p.covariance).min() > 0 and np.linalg.eigvalsh(p.precision).min() > 0
    assert np.allclose(layout.class_theta(p), theta[: layout.per_class])  # round trip
    _, dP = layout.class_derivatives(theta, "c")
    eps = 1e-6
    for j in range(layout.per_class):
        e = np.zeros(layout.size)
        e[j] = eps
        fd = (layout.unpack(theta + e)["c"].precision - layout.unpack(theta - e)["c"].precision) / (2 * eps)
        assert np.allclose(dP[:, :, j], fd, rtol=1e-4, atol=1e-6 * np.abs(fd).max() + 1e-9)


@given(st.integers(0, 1000))
def test_arc_length_jacobian(seed):
    rng = np.random.default_rng(seed)
    P = np.cumsum(rng.uniform(0.001, 0.01, (40, 2)) * rng.choice([-1, 1], (40, 2)), axis=0)
    D = rng.normal(size=(40, 2, 2))
    q, dq = resample_with_jacobian(P, D, 30)
    eps = 1e-7
    step = np.array([0.3, -0.7])
    q2, _ = resample_with_jacobian(P + eps * (D @ step), D, 30)
    assert np.abs((q2 - q) / eps - dq @ step).max() <= 1e-3 * max(1.0, np.abs(dq @ step).max())


SETTINGS = ControllerSettings(30, 0.02, 10, 1e-6, Limits.uniform(2, 5.0, 0.3, [-0.1, -0.1], [0.3, 0.3]), 10.0, 1e-3)
Q = np.full(2, 1e4)
LAYOUT = ParamLayout(2, ("cat",))
TRUE = ClassParams(30.0, np.diag([0.025**2, 0.02**2]))


def nominal(start, goal, T, dt=0.02):
    K = round(T / dt)
    s = np.arange(K + 1) * dt / T
    sm = 10 * s**3 - 15 * s**4 + 6 * s**5
    dsm = (30 * s**2 - 60 * s**3 + 30 * s**4) / T
    d = goal - start
    n = np.array([-d[1], d[0]])
    p = start + np.outer(sm, d) + np.outer(0.3 * np.sin(np.pi * sm), n)
    v = np.outer(dsm, d) + np.outer(0.3 * np.pi * np.cos(np.pi * sm) * dsm, n)
    return p, v


def make_demos(rng, count, noise):
    """Demonstrations produced by the project's own controller with known parameters, plus smooth noise."""
    out = []
    for i in range(count):
        start = rng.normal(0, 0.002, 2)
        goal = np.array([0.15, 0.1]) + rng.normal(0, 0.002, 2)
        rp, rv = nominal(start, goal, 3.0 + rng.uniform(-0.2, 0.2))
        k = rng.integers(len(rp) // 3, 2 * len(rp) // 3)
        tangent = rv[k] / np.linalg.norm(rv[k])
        pos = rp[k] + rng.choice([-1, 1]) * rng.uniform(0.006, 0.018) * np.array([-tangent[1], tangent[0]])
        frames = path_frames(rp, pos[None])
        prob = DemoProblem(f"d{i}", np.r_[start, 0, 0], rp, rv, np.zeros_like(rp), ("cat",), pos[None], frames)
        clean = simulate(prob, SETTINGS, LAYOUT, LAYOUT.pack({"cat": TRUE}), Q).p
        jitter = gaussian_filter1d(rng.normal(size=clean.shape), 5, axis=0)
        noisy = clean + jitter / jitter.std() * noise
        out.append(DemoProblem(prob.name, prob.s0, rp, rv, noisy, ("cat",), pos[None], frames))
    return out


def test_ioc_recovers_known_parameters_to_the_noise_level():
    rng = np.random.default_rng(0)
    train, test = make_demos(rng, 8, 0.001), make_demos(rng, 4, 0.001)
    truth = LAYOUT.pack({"cat": TRUE})
    res = fit(train, SETTINGS, LAYOUT, Q, restarts=1)
    noise_level = np.sqrt(loss(test, SETTINGS, LAYOUT, truth, Q))
    held_out = np.sqrt(loss(test, SETTINGS, LAYOUT, res.theta, Q))
    start = np.sqrt(loss(test, SETTINGS, LAYOUT, np.array([np.log(3.0), np.log(0.05), np.log(0.05), 0.0]), Q))
    assert start > 3 * noise_level  # a wrong reward is clearly worse than the noise
    assert held_out <= 1.05 * noise_level
    learned = LAYOUT.unpack(res.theta)["cat"]
    assert np.linalg.eigvalsh(learned.covariance).min() > 0
    assert abs(np.log(learned.weight / TRUE.weight)) < 0.5


def test_residual_jacobian_matches_finite_differences():
    rng = np.random.default_rng(5)
    probs = make_demos(rng, 2, 0.0)
    theta = LAYOUT.pack({"cat": ClassParams(20.0, np.array([[0.022**2, 1e-5], [1e-5, 0.018**2]]))})
    _, J = residuals(probs, SETTINGS, LAYOUT, theta, Q, jacobian=True)
    eps = 1e-6
    for j in range(LAYOUT.size):
        e = np.zeros(LAYOUT.size)
        e[j] = eps
        fd = (residuals(probs, SETTINGS, LAYOUT, theta + e, Q) - residuals(probs, SETTINGS, LAYOUT, theta - e, Q))
        fd /= 2 * eps
        assert np.linalg.norm(J[:, j] - fd) <= 0.05 * np.linalg.norm(fd) + 1e-9


SETTINGS_3D = ControllerSettings(20, 0.02, 10, 1e-6,
                                 Limits.uniform(3, 5.0, 0.3, [-0.1, -0.1, -0.25], [0.3, 0.3, -0.05]), 10.0, 1e-3)
LAYOUT_3D = ParamLayout(3, ("pole",))


def instrument_problems(instrument: bool) -> list[DemoProblem]:
    """3-D reaches at z = -0.15 m past an object above the path, beside the shaft (the RCM is the origin)."""
    out = []
    for i, (gy, side) in enumerate(((0.10, 1.0), (0.08, -1.0))):
        start, goal = np.array([0.0, 0.0, -0.15]), np.array([0.15, gy, -0.15])
        rp2, rv2 = nominal(start[:2], goal[:2], 2.0)
        rp = np.column_stack([rp2, np.full(len(rp2), -0.15)])
        rv = np.column_stack([rv2, np.zeros(len(rv2))])
        k = len(rp) // 2
        pos = 0.6 * rp[k] + side * np.array([0.006, -0.004, 0.0])
        out.append(DemoProblem(f"p{i}", np.r_[start, 0, 0, 0], rp, rv, rp.copy(), ("pole",), pos[None],
                               path_frames(rp, pos[None]), instrument=(instrument,)))
    return out


def test_an_instrument_class_is_learned_with_its_term_at_the_shaft_and_exact_jacobians():
    theta = LAYOUT_3D.pack({"pole": ClassParams(20.0, np.diag([0.02**2, 0.015**2, 0.02**2]))})
    shaft = instrument_problems(True)
    tip = instrument_problems(False)
    r_shaft, J = residuals(shaft, SETTINGS_3D, LAYOUT_3D, theta, np.full(3, 1e4), jacobian=True)
    r_tip = residuals(tip, SETTINGS_3D, LAYOUT_3D, theta, np.full(3, 1e4))
    # the object is 6 cm above the tip's path: only the shaft feels it
    assert np.abs(r_shaft - r_tip).max() > 1e-3
    eps = 1e-6
    for j in range(LAYOUT_3D.size):
        e = np.zeros(LAYOUT_3D.size)
        e[j] = eps
        fd = (residuals(shaft, SETTINGS_3D, LAYOUT_3D, theta + e, np.full(3, 1e4))
              - residuals(shaft, SETTINGS_3D, LAYOUT_3D, theta - e, np.full(3, 1e4))) / (2 * eps)
        assert np.linalg.norm(J[:, j] - fd) <= 0.05 * np.linalg.norm(fd) + 1e-9
