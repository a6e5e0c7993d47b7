"""The servo lag measured from commands and measurements (:mod:`wary.controller.service.lag`), alone
and in the closed loop of :class:`tests.test_service_control.Loop` (an ideal arm with a pure delay)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from wary.controller.service.lag import LagTracker, fit_lag
from wary.controller.service.states import HOLDING, STOPPED

from tests.support.control_loop import Loop

TICK = 0.002


def commands(duration: float, speed: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Command times (n,) s and a 2 cm circle (n, 2) m at ``speed`` m/s, one command per tick."""
    t = np.arange(0.0, duration, TICK)
    a = speed / 0.02 * t + rng.uniform(0, 2 * np.pi)
    return t, 0.02 * np.stack([np.cos(a), np.sin(a)], axis=1)


def delayed(t, x, lag, offset, noise, rng, jitter=0.0005):
    """Measurements of an arm that shows each command ``lag`` s later, with an offset and noise."""
    arr = t[200:] + rng.uniform(0.0, jitter, len(t) - 200)
    idx = np.searchsorted(t, arr - lag, side="right") - 1
    return arr, x[idx] + offset + rng.normal(0.0, noise, (len(arr), 2))


@settings(max_examples=40, deadline=None)
@given(lag=st.floats(0.0, 0.045), speed=st.floats(0.02, 0.08), seed=st.integers(0, 2**31 - 1))
def test_the_fit_recovers_a_pure_delay_despite_an_offset_and_noise(lag, speed, seed):
    rng = np.random.default_rng(seed)
    t, x = commands(1.0, speed, rng)
    arr, m = delayed(t, x, lag, offset=rng.uniform(-0.002, 0.002, 2), noise=5e-5, rng=rng)
    fit = fit_lag(t, x, arr[-100:], m[-100:], np.arange(0.0, 0.0505, 0.001))
    assert fit is not None and abs(fit.lag - lag) <= TICK + 4 * fit.sigma, (fit, lag)  # held commands: a tick
    assert fit.rms < 2e-4 and fit.travel > 0.15 * speed  # the window is 0.2 s


def test_a_window_older_than_every_command_cannot_be_judged():
    t = np.arange(1.0, 2.0, TICK)
    assert fit_lag(t, np.zeros((len(t), 2)), np.array([0.5, 0.6]), np.zeros((2, 2)), np.array([0.0, 0.01])) is None


def feed(tracker: LagTracker, t, x, arr, m) -> list:
    """Commands and measurements in arrival order, as the control loop gives them."""
    tracker.reset(x[0], t[0])
    fits, i = [], 0
    for a, p in zip(arr, m, strict=True):
        while i < len(t) and t[i] <= a:
            tracker.command(t[i], x[i])
            i += 1
        f = tracker.measured(a, p)
        if f is not None:
            fits.append(f)
    return fits


def test_the_tracker_accepts_a_delay_and_reports_the_median():
    rng = np.random.default_rng(3)
    t, x = commands(2.0, 0.05, rng)
    arr, m = delayed(t, x, 0.027, offset=np.array([1e-3, -5e-4]), noise=3e-5, rng=rng)
    tr = LagTracker()
    fits = feed(tr, t, x, arr, m)
    assert len(fits) >= 20 and tr.accepted == len(fits)
    assert tr.estimate == pytest.approx(0.027, abs=0.0015)
    s = tr.summary()
    assert s["last_fit"]["verdict"] == "accepted" and s["estimate_ms"] == pytest.approx(27.0, abs=1.5)


@pytest.mark.parametrize("case, verdict", [("rest", "too little motion"), ("blocked", "not a delay"),
                                           ("too long", "at the longest delay tried")])
def test_the_tracker_refuses_what_a_delay_does_not_explain(case, verdict):
    rng = np.random.default_rng(5)
    t, x = commands(2.0, 0.05, rng)
    if case == "rest":
        x = np.full_like(x, 0.01)
    arr, m = delayed(t, x, 0.08 if case == "too long" else 0.01, offset=np.zeros(2), noise=3e-5, rng=rng)
    if case == "blocked":
        m[:] = m[0]  # the arm stopped following
    tr = LagTracker(max_lag=0.05)
    assert feed(tr, t, x, arr, m) == []
    assert tr.fits > 20 and tr.accepted == 0 and tr.estimate is None
    assert tr.last_verdict.startswith(verdict), tr.last_verdict


def test_tracker_parameters_are_checked():
    with pytest.raises(ValueError, match="max_lag > 0"):
        LagTracker(max_lag=0.0)


# --------------------------------------------------------------------------- in the closed loop


def test_a_long_lag_is_measured_and_with_adapt_lag_the_arm_still_reaches(planar_model_dir):
    # 60 ms between a setpoint and the measurement that shows it (a remote arm): with the default
    # 3 ms the innovation is ~speed * 57 ms and trips the 5 mm tracking-error stop; measured and
    # used, the estimate follows the arm and the motion reaches the goal
    ends = {}
    for adapt in (False, True):
        loop = Loop(planar_model_dir, [0.0, 0.0], adapt_lag=adapt)
        loop.arm.lag = 0.060
        loop.send_goal([0.15, 0.1])
        loop.run(10.0, loop.until_state(HOLDING, STOPPED))
        ends[adapt] = (loop.ctl.state, loop.ctl.reason, loop.ctl.status()["servo_lag"], loop.path[-1])
    state, reason, lag, _ = ends[False]
    assert state == STOPPED and reason.startswith("tracking error"), reason
    assert lag["estimate_ms"] == pytest.approx(60.0, abs=2.5) and lag["in_use_ms"] == 3.0, lag  # measured anyway
    state, reason, lag, last = ends[True]
    assert state == HOLDING, reason
    assert np.linalg.norm(last - np.array([0.15, 0.1])) < 0.002
    assert lag["in_use_ms"] == pytest.approx(60.0, abs=2.5) and lag["adapt"] is True, lag


def test_with_adapt_lag_a_blocked_arm_is_still_a_tracking_error(planar_model_dir):
    loop = Loop(planar_model_dir, [0.0, 0.0], adapt_lag=True)
    loop.send_goal([0.15, 0.1])
    loop.run(1.0)
    loop.arm.blocked = True
    loop.run(1.0, loop.until_state(STOPPED))
    assert loop.ctl.state == STOPPED and "tracking error" in loop.ctl.reason
    assert loop.ctl.status()["servo_lag"]["in_use_ms"] <= 5.0  # the block never became a long lag
