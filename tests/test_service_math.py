"""The service's pure pieces: plans between model steps, references, the clamp, the estimator, figures."""

from __future__ import annotations

import argparse

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from wary.controller.base.errors import InputError
from wary.controller.mpc.receding import reference_window, shift_warm_start
from wary.controller.problem.limits import Limits
from wary.controller.service.estimator import StateEstimator
from wary.controller.service.figures import BIN, Histogram, LoopFigures
from wary.controller.service.frames import TaskFrame
from wary.controller.service.limiter import SetpointLimiter
from wary.controller.service.settings import ServiceSettings
from wary.controller.service.trajectory import reference_at, shift_actions, state_at


def double_integrator(s0, U, dt):
    d = U.shape[1]
    X = [np.asarray(s0, float)]
    for a in U:
        p, v = X[-1][:d], X[-1][d:]
        X.append(np.concatenate([p + v * dt + 0.5 * a * dt * dt, v + a * dt]))
    return np.array(X)


def test_state_at_is_exact_at_and_between_model_steps():
    rng = np.random.default_rng(0)
    dt = 0.02
    U = rng.normal(size=(30, 2))
    s0 = np.array([0.01, -0.02, 0.1, 0.05])
    X = double_integrator(s0, U, dt)
    for k in (0, 1, 7, 30):
        p, v = state_at(s0, U, dt, k * dt)
        np.testing.assert_allclose(p, X[k, :2], atol=1e-12)
        np.testing.assert_allclose(v, X[k, 2:], atol=1e-12)
    # inside the first step the acceleration is constant: p0 + v0 t + a0 t^2 / 2
    t = 0.002
    p, v = state_at(s0, U, dt, t)
    np.testing.assert_allclose(p, s0[:2] + s0[2:] * t + 0.5 * U[0] * t * t, atol=1e-15)
    np.testing.assert_allclose(v, s0[2:] + U[0] * t, atol=1e-15)
    # past the horizon: coasting at the last velocity
    p, _ = state_at(s0, U, dt, 31 * dt)
    np.testing.assert_allclose(p, X[-1, :2] + X[-1, 2:] * dt, atol=1e-12)


def test_shift_actions_matches_whole_step_shift_and_interpolates():
    U = np.arange(20.0).reshape(10, 2)
    np.testing.assert_allclose(shift_actions(U, 0.0), U)
    np.testing.assert_allclose(shift_actions(U, 1.0), shift_warm_start(U))
    half = shift_actions(U, 0.5)
    np.testing.assert_allclose(half[:-1], 0.5 * (U[:-1] + U[1:]))
    np.testing.assert_allclose(half[-1], U[-1])


def test_reference_at_whole_steps_is_the_reference_window():
    t = np.linspace(0, 1, 51)
    ref_p = np.column_stack([t, t**2])
    ref_v = np.column_stack([np.ones_like(t), 2 * t])
    for k in (0, 10, 40, 49, 50, 60):
        rp, rv = reference_at(ref_p, ref_v, 0.02, k * 0.02, 20)
        wp, wv = reference_window(ref_p, ref_v, k, 20)
        np.testing.assert_allclose(rp, wp, atol=1e-12)
        np.testing.assert_allclose(rv, wv, atol=1e-12)
    rp, _ = reference_at(ref_p, ref_v, 0.02, 0.5 * 0.02, 3)
    np.testing.assert_allclose(rp[0], 0.5 * (ref_p[0] + ref_p[1]))


LIMITS = Limits.uniform(2, 3.0, 0.25, [-0.05, -0.05], [0.25, 0.2])


@given(st.lists(st.tuples(st.floats(-0.2, 0.4), st.floats(-0.2, 0.4)), min_size=2, max_size=40),
       st.lists(st.floats(0.001, 0.004), min_size=40, max_size=40))
def test_limiter_output_respects_every_limit(points, steps):
    lim = SetpointLimiter(LIMITS)
    lim.reset(np.array([0.05, 0.05]), 0.0)
    T, prev, v_prev = 0.0, np.array([0.05, 0.05]), np.zeros(2)
    for p, h in zip(points, steps, strict=False):
        T += h
        out = lim.clamp(np.array(p), T).position
        v = (out - prev) / h
        assert np.all(np.abs(v) <= LIMITS.vel + 1e-9)
        assert np.all(np.abs(v - v_prev) <= LIMITS.acc * h + 1e-9)
        assert LIMITS.contains(out, 1e-12)
        prev, v_prev = out, v


def test_limiter_leaves_a_feasible_sequence_alone():
    lim = SetpointLimiter(LIMITS)
    lim.reset(np.zeros(2), 0.0)
    h, a = 0.002, np.array([2.0, -1.0])  # inside the 3 m/s^2 limit
    for k in range(1, 40):
        t = k * h
        res = lim.clamp(0.5 * a * t * t, t)
        assert not res.clamped
        np.testing.assert_allclose(res.position, 0.5 * a * t * t, atol=1e-12)
    assert lim.clamps == 0
    jump = lim.clamp(np.array([0.1, 0.1]), 40 * h)  # 10 cm in 2 ms
    assert jump.clamped and lim.clamps == 1


def test_estimator_compensates_the_servo_lag_and_follows_a_push():
    lag, period = 0.004, 0.002
    est = StateEstimator(lag, tau=0.0)
    est.reset(np.zeros(2), 0.0)
    v = np.array([0.1, 0.0])
    for k in range(1, 20):  # the arm follows the commands exactly, lag late
        t = k * period
        est.record(t, v * t)
    t = 20 * period
    measured = v * (t - lag)  # what the arm shows at t
    p = est.estimate(v * t, measured, t, period)
    np.testing.assert_allclose(est.innovation, 0.0, atol=1e-12)
    np.testing.assert_allclose(p, v * t)
    pushed = est.estimate(v * t, measured + np.array([0.0, 0.003]), t, period)  # pushed 3 mm aside
    np.testing.assert_allclose(pushed, v * t + [0.0, 0.003], atol=1e-12)
    filtered = StateEstimator(lag, tau=0.03)
    filtered.reset(np.zeros(2), 0.0)
    p = filtered.estimate(np.zeros(2), np.array([0.0, 0.003]), 0.01, period)
    alpha = 1 - np.exp(-period / 0.03)
    np.testing.assert_allclose(p, [0.0, alpha * 0.003])


def test_histogram_percentiles_are_within_one_bin_of_numpy():
    rng = np.random.default_rng(3)
    x = rng.gamma(4.0, 2e-4, size=5000)
    h = Histogram()
    for v in x:
        h.add(float(v))
    for q in (50, 99):
        assert abs(h.percentile(q) - np.percentile(x, q)) <= BIN
    assert h.maximum == x.max() and h.n == len(x)
    assert Histogram().percentile(50) is None


def test_loop_figures_count_gaps_latency_and_deadline_misses():
    f = LoopFigures(0.002)
    t = 10.0
    for k in range(100):
        t += 0.002 if k != 50 else 0.0045  # one late command
        f.sent(t, t - 0.0003, t - 0.0005)
    f.stream_ended()
    f.sent(t + 1.0, t + 0.9997, None)  # a new stream: no gap counted
    s = f.summary(t + 1.0)["run"]
    assert s["deadline_misses"] == 1
    assert s["gap_max_ms"] == pytest.approx(4.5)
    assert s["latency_p50_ms"] == pytest.approx(0.5, abs=0.021)
    assert 480 < s["rate_hz"] < 500


def test_task_frame_round_trip_and_plane_distance():
    f = TaskFrame(2, np.array([-0.1, -0.075, -0.15]))
    p = f.to_base(np.array([0.2, 0.15]))
    np.testing.assert_allclose(p, [0.1, 0.075, -0.15])
    np.testing.assert_allclose(f.to_task(p + np.array([0, 0, 0.004])), [0.2, 0.15])
    assert f.off_plane(p + np.array([0, 0, 0.004])) == pytest.approx(0.004)
    f3 = TaskFrame(3)
    np.testing.assert_allclose(f3.to_task(p), p)
    assert f3.off_plane(p) == 0.0


def test_settings_reject_unknown_keys_and_bad_values_naming_the_option():
    from wary.controller.base.validation import validate_model
    from wary.controller.commands.run import settings_from_args

    with pytest.raises(InputError, match="speed: unknown key"):
        validate_model(ServiceSettings, {"speed": 3})
    args = argparse.Namespace(rate=-5.0, plane_origin=None)
    with pytest.raises(InputError, match="--rate: Input should be greater than 0"):
        settings_from_args(args)
    ok = settings_from_args(argparse.Namespace(rate=250.0, plane_origin=[0.0, 0.0, -0.1]))
    assert ok.period == pytest.approx(0.004) and ok.plane_origin == (0.0, 0.0, -0.1)
