"""Controlled stops: a protective stop brakes along the motion at the acceleration limit, then holds."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from wary.controller.problem.limits import Limits
from wary.controller.service.brake import Brake, braking_deceleration, stop_distance_bound
from wary.controller.service.states import HOLDING, STOPPED
from wary.controller.wire.codec import Detection

from tests.support.control_loop import PERIOD, Loop

LIMITS3 = Limits(np.array([3.0, 2.0, 4.0]), np.array([0.25, 0.2, 0.3]), np.full(3, -1.0), np.full(3, 1.0))


def brake_profile(brake: Brake, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The points the brake sends at ``times`` (s), with the time of each, from its first point."""
    pts, ts = [brake.position.copy()], [brake.t]
    for T in times:
        p = brake.step(T)
        if p is None:
            break
        pts.append(p)
        ts.append(T)
    return np.array(ts), np.array(pts)


def decelerations(t: np.ndarray, p: np.ndarray, v0: np.ndarray) -> np.ndarray:
    """Per-axis |change of the average velocity| / interval, as the limiter measures it (the first from v0)."""
    v = np.vstack([v0, np.diff(p, axis=0) / np.diff(t)[:, None]])
    return np.abs(np.diff(v, axis=0)) / np.diff(t)[:, None]


@pytest.mark.parametrize("seed", range(6))
def test_a_brake_from_full_speed_keeps_every_axis_within_its_limit_and_the_stop_within_the_bound(seed):
    rng = np.random.default_rng(seed)
    # full speed: every axis at its velocity limit, signs at random (seed 0: the fastest diagonal)
    v0 = LIMITS3.vel * (np.ones(3) if seed == 0 else rng.choice([-1.0, 1.0], 3) * rng.uniform(0.3, 1.0, 3))
    brake = Brake.start(np.zeros(3), v0, 0.0, LIMITS3, 0.0, np.array([0, 0, 0, 1.0]), "test")
    # ticks 2 ms apart with the node's jitter (a late tick, an early one)
    times = np.cumsum(PERIOD * rng.uniform(0.5, 1.5, 400))
    t, p = brake_profile(brake, times)
    assert brake.done and t[-1] < times[-1]
    a = decelerations(t, p, v0)
    assert np.all(a <= LIMITS3.acc * (1 + 1e-9))
    # one axis brakes at exactly its limit: the deceleration is the largest a straight line allows
    assert np.max(a[:-1] / LIMITS3.acc) == pytest.approx(1.0, rel=1e-6)
    speed = float(np.linalg.norm(v0))
    dist = float(np.linalg.norm(p[-1] - p[0]))
    assert dist <= stop_distance_bound(speed, brake.decel, 1.5 * PERIOD)
    assert dist >= speed ** 2 / (2 * brake.decel) - speed * 1.5 * PERIOD  # it did brake, not freeze
    # along the motion: every point on the line ahead
    off = p - np.outer(np.linalg.norm(p, axis=1), v0 / speed)
    assert np.max(np.abs(off)) < 1e-12


def test_the_braking_deceleration_is_the_largest_straight_line_one():
    acc = np.array([3.0, 3.0])
    assert braking_deceleration(np.array([0.2, 0.0]), acc) == pytest.approx(3.0)
    assert braking_deceleration(np.array([0.2, 0.2]), acc) == pytest.approx(3.0 * np.sqrt(2))
    assert braking_deceleration(np.array([0.0, -0.1]), np.array([3.0, 1.0])) == pytest.approx(1.0)
    assert braking_deceleration(np.zeros(2), acc) == pytest.approx(3.0)
    at_rest = Brake.start(np.zeros(2), np.zeros(2), 0.0, Limits.uniform(2, 3.0, 0.25, [-1, -1], [1, 1]), 0.0,
                          np.array([0, 0, 0, 1.0]), "test")
    assert at_rest.done and at_rest.step(0.002) is None


def test_the_workspace_box_clips_a_brake():
    lim = Limits.uniform(2, 3.0, 0.25, [-0.1, -0.1], [0.001, 0.1])
    brake = Brake.start(np.zeros(2), np.array([0.25, 0.0]), 0.0, lim, 0.0, np.array([0, 0, 0, 1.0]), "test")
    _, p = brake_profile(brake, PERIOD * np.arange(1, 200))
    assert np.all(p[:, 0] <= 0.001 + 1e-12)


def fast_loop(model_dir, vel: float, **settings) -> Loop:
    """A planar loop whose model's velocity limit is ``vel`` m/s, so that a long motion runs at full speed."""
    loop = Loop(model_dir, [-0.05, -0.05], **settings)
    limits = loop.model.settings.limits
    slow = dataclasses.replace(limits, vel=np.full(limits.dim, vel))
    model = dataclasses.replace(loop.model, settings=dataclasses.replace(loop.model.settings, limits=slow))
    loop.ctl._use_model(model, loop.catalogue)
    loop.model = model
    return loop


def run_to_full_speed(loop: Loop, vel: float) -> np.ndarray:
    """Tick until the last command moves at ``vel`` m/s on an axis; its velocity (d,) m/s."""
    for _ in range(2000):
        loop.step()
        if len(loop.commands) > 3:
            (t1, p1), (t2, p2) = loop.commands[-2:]
            if np.max(np.abs(p2 - p1) / (t2 - t1)) >= vel * (1 - 1e-3):
                break
    (t1, p1), (t2, p2) = loop.commands[-2:]
    v = (p2 - p1) / (t2 - t1)
    assert np.max(np.abs(v)) == pytest.approx(vel, rel=1e-3), "never reached full speed"
    return v


def test_a_protective_stop_from_full_speed_brakes_within_the_limits_then_holds(planar_model_dir):
    loop = fast_loop(planar_model_dir, 0.08)
    limits = loop.model.settings.limits
    goal = np.array([0.15, 0.1])
    loop.send_goal(goal)
    v_stop = run_to_full_speed(loop, 0.08)
    n_stop = len(loop.commands)
    here = loop.path[-1]
    ahead = here + 0.012 * (goal - here) / np.linalg.norm(goal - here)
    loop.set_detections([Detection("chair", loop.frame.to_base(ahead), np.full(3, 0.05), id="chair_0")])
    loop.step()
    assert loop.ctl.state == STOPPED and loop.ctl.reason.startswith("protective stop")
    status = loop.ctl.status()
    json.dumps(status, allow_nan=False)
    assert status["braking"] is True and status["brake"]["active"] is True
    speed = float(np.linalg.norm(v_stop))
    decel = status["brake"]["decel_mps2"]
    assert status["brake"]["speed_mps"] == pytest.approx(speed, abs=2e-6)
    assert status["brake"]["stop_distance_m"] == pytest.approx(speed ** 2 / (2 * decel), abs=2e-6)
    loop.run(0.3)
    assert loop.ctl.state == STOPPED and not loop.ctl.status()["braking"]
    braking = loop.commands[n_stop - 2:]
    t = np.array([c[0] for c in braking])
    p = np.array([c[1] for c in braking])
    v = np.diff(p, axis=0) / np.diff(t)[:, None]
    a = np.abs(np.diff(v, axis=0)) / np.diff(t)[1:, None]
    assert np.all(a <= limits.acc * 1.05)
    # the last command is at rest: the last average velocity is within one step of the limit from zero
    assert np.all(np.abs(v[-1]) <= limits.acc * 2 * PERIOD)
    dist = float(np.linalg.norm(p[-1] - p[1]))
    assert dist <= stop_distance_bound(speed, decel, PERIOD)
    assert dist == pytest.approx(loop.ctl.status()["brake"]["travelled_m"], abs=2e-6)
    assert loop.ctl.counts["brakes"] == 1
    print(f"stop from {1000 * speed:.0f} mm/s: {1000 * dist:.2f} mm (bound "
          f"{1000 * stop_distance_bound(speed, decel, PERIOD):.2f} mm), in {t[-1] - t[1]:.3f} s")
    held = len(loop.commands)
    loop.run(0.2)
    assert len(loop.commands) == held  # holds while the plan from rest collides
    loop.set_detections([Detection("chair", loop.frame.to_base(ahead + np.array([0.0, 0.1])), np.full(3, 0.05),
                                   id="chair_0")])
    loop.run(10.0, loop.until_state(HOLDING))
    assert loop.ctl.state == HOLDING and loop.ctl.counts["pauses"] == 1


def test_a_stale_arm_while_braking_stops_streaming_at_once(planar_model_dir):
    loop = fast_loop(planar_model_dir, 0.08, stale_after=0.015)
    loop.send_goal([0.15, 0.1])
    run_to_full_speed(loop, 0.08)
    loop.fresh = False
    t_silent = loop.t
    loop.run(0.004)
    loop.perception_ok = False  # a malformed obstacle list: a pause, braking (for longer than the 11 ms left)
    loop.step()
    status = loop.ctl.status()
    assert status["braking"] and status["brake"]["speed_mps"] / status["brake"]["decel_mps2"] > 0.02
    loop.run(0.3, loop.until_state(STOPPED))
    loop.run(0.2)
    status = loop.ctl.status()
    assert "stale" in loop.ctl.reason and not status["braking"] and "stale" in status["brake"]["cut_short"]
    assert loop.commands[-1][0] - t_silent <= loop.ctl.settings.stale_after + 2 * PERIOD
