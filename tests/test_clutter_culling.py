"""A cluttered scene: culling, the K nearest along the plan, the scene built off the loop, the broad phase.

Unit tests on the pure culling math and on the obstacle tracker with the planar model's classes (the
check's broad phase is in tests/test_collision.py);
the controller ticked on a simulated clock (tests/support/control_loop.py) shows that the check still
stops for a near obstacle among 300 far ones. The real processes are in
tests/integration/test_clutter.py.
"""

from __future__ import annotations

import logging

import numpy as np
import pytest
from wary.controller.obstacles.culling import (
    clearance_bounds,
    horizon_reach,
    nearest_by_clearance,
    region_distance,
    within_reach,
)
from wary.controller.service.inbox import Inbox
from wary.controller.service.inputs import DetectionsSample
from wary.controller.service.perception import SLACK, ObstacleTracker, PerceptionHint
from wary.controller.service.states import State
from wary.controller.wire import codec
from wary.controller.wire.detections import DetectionTable

from tests.support.clutter import far_detections, near_detections
from tests.support.control_loop import ORIGIN, Loop

# ---------------------------------------------------------------------------------------------- pure culling


def test_horizon_reach_is_the_speed_limit_over_the_horizon():
    assert horizon_reach(np.array([0.3, 0.4]), 10, 0.02) == pytest.approx(0.5 * 0.2)


def test_the_shaft_region_is_the_segment_from_the_rcm_to_the_tool():
    tool = np.array([0.0, 0.0, -0.2])
    pts = np.array([[0.03, 0.0, -0.1], [0.0, 0.0, 0.05], [0.0, 0.04, -0.25]])
    np.testing.assert_allclose(region_distance(pts, tool, shaft=True), [0.03, 0.05, np.hypot(0.04, 0.05)])
    np.testing.assert_allclose(region_distance(pts, tool, shaft=False), np.linalg.norm(pts - tool, axis=1))


def test_within_reach_culls_exactly_beyond_reach_plus_radius():
    tool = np.zeros(2)
    pts = np.array([[0.30, 0.0], [0.31, 0.0], [0.0, -0.5], [1.0, 1.0]])
    radii = np.array([0.05, 0.05, 0.3, np.inf])  # an unknown reach is never culled
    assert within_reach(pts, radii, tool, 0.25, shaft=False).tolist() == [True, False, True, True]


def test_the_k_nearest_are_the_smallest_clearance_bounds_along_the_plan():
    rng = np.random.default_rng(3)
    pts = rng.uniform(-0.2, 0.2, (60, 2))
    body = rng.uniform(0.0, 0.03, 60)
    plan = np.column_stack([np.linspace(-0.1, 0.1, 31), np.zeros(31)])
    chosen = nearest_by_clearance(pts, body, plan, 16)
    brute = np.array([min(np.linalg.norm(p - x) for x in plan) for p in pts]) - body
    np.testing.assert_allclose(clearance_bounds(pts, body, plan), brute)
    assert chosen.tolist() == np.argsort(brute, kind="stable")[:16].tolist()
    assert np.all(np.diff(brute[chosen]) >= 0)
    assert nearest_by_clearance(pts, body, plan, 0).shape == (0,)


# ---------------------------------------------------------------------------------------------- the tracker


def _tracker(planar_model_dir, max_obstacles: int = 16) -> tuple[ObstacleTracker, object]:
    loop = Loop(planar_model_dir, [0.0, 0.0])
    rt = loop.ctl.runtime
    tr = ObstacleTracker(loop.catalogue, 2, rt.horizon, frame=rt.frame, vel=rt.limits.vel, dt=rt.dt,
                         Q=rt.weights.Q, max_obstacles=max_obstacles)
    return tr, rt


def _table(dets, stamp: float = 1.0) -> DetectionTable:
    return DetectionTable.of(dets, stamp, "PSM1_base")


def test_far_detections_are_culled_and_near_ones_checked_and_solved(planar_model_dir):
    tr, rt = _tracker(planar_model_dir)
    lim = rt.limits
    far = far_detections(lim.lower, lim.upper, 300, np.random.default_rng(1), plane_origin=ORIGIN)
    path = np.column_stack([np.linspace(0.0, 0.2, 101), np.linspace(0.0, 0.15, 101)])
    near = near_detections(path, 3, plane_origin=ORIGIN)
    hint = PerceptionHint(tool=np.array([0.1, 0.075]), plan=path[40:71])
    assert tr.advance(_table([*far[:150], *near, *far[150:]]), hint, None, False)
    c = tr.summary()
    assert (c["received"], c["read"], c["in_check"], c["in_solver"], c["culled"]) == (303, 303, 3, 3, 300)
    assert sorted(tr.keys) == ["near_0", "near_1", "near_2"]
    assert tr.terms.count == 3 and tr.obstacle_set(np.zeros((rt.horizon + 1, 2))).count == 3


def test_the_solver_gets_the_k_nearest_along_the_plan_and_the_check_sees_all_within_reach(planar_model_dir):
    tr, _ = _tracker(planar_model_dir, max_obstacles=16)
    path = np.column_stack([np.linspace(0.0, 0.2, 101), np.linspace(0.0, 0.15, 101)])
    rng = np.random.default_rng(2)
    dets = [codec.Detection("marker", np.asarray(ORIGIN) + np.append(p, 0.0), np.zeros(3), id=f"m{i}")
            for i, p in enumerate(path[rng.integers(0, 101, 40)] + rng.uniform(-0.06, 0.06, (40, 2)))]
    plan = path[30:61]
    tr.advance(_table(dets), PerceptionHint(tool=path[30], plan=plan), None, False)
    c = tr.summary()
    assert (c["read"], c["in_check"], c["in_solver"], c["culled"]) == (40, 40, 16, 0)
    pos = np.array([tr.builder.frame.to_task(d.position) for d in dets])
    body = tr.builder.rows(_table(dets))[3]
    want = {f"m{i}" for i in nearest_by_clearance(pos, body, plan, 16)}
    solver_keys = {tr.keys[r] for r in tr.scene.solver_rows}
    assert solver_keys == want
    assert tr.keys[0] in want  # the tracked list is nearest first


def test_the_scene_is_built_by_the_worker_not_in_the_tick(planar_model_dir):
    """Handed to the worker, a message changes nothing in the loop until the worker's scene is swapped in."""
    tr, _ = _tracker(planar_model_dir)
    jobs = []
    dets = [codec.Detection("cat", np.asarray(ORIGIN) + np.array([0.1, 0.05, 0.0]), np.zeros(3), id="c")]
    hint = PerceptionHint(tool=np.array([0.1, 0.0]))
    assert not tr.advance(_table(dets), hint, jobs.append, False)
    assert len(jobs) == 1 and tr.count == 0
    jobs.pop()()  # the worker runs it
    assert tr.advance(None, hint, jobs.append, False) and tr.keys == ["c"]
    # the tool moved past REFRESH from the scene's anchor: a new scene is asked for, not built here
    assert not tr.advance(None, PerceptionHint(tool=np.array([0.1 + 0.6 * SLACK, 0.0])), jobs.append, False)
    assert len(jobs) == 1 and tr.inline_builds == 0
    # past SLACK while streaming (the worker is behind): built here, and counted
    assert tr.advance(None, PerceptionHint(tool=np.array([0.1 + 1.2 * SLACK, 0.0])), jobs.append, True)
    assert tr.inline_builds == 1 and tr.scene.anchor[0] == pytest.approx(0.1 + 1.2 * SLACK)


def test_a_static_scene_published_again_starts_no_build_and_a_change_does(planar_model_dir):
    tr, _ = _tracker(planar_model_dir)
    jobs = []
    cat = codec.Detection("cat", np.asarray(ORIGIN) + np.array([0.1, 0.05, 0.0]), np.zeros(3), id="c")
    hint = PerceptionHint(tool=np.array([0.1, 0.0]))
    tr.advance(_table([cat], stamp=1.0), hint, jobs.append, False)
    jobs.pop()()
    tr.advance(None, hint, jobs.append, False)
    for k in range(5):  # the same detections, newer stamps: nothing to build
        tr.advance(_table([cat], stamp=1.1 + 0.1 * k), hint, jobs.append, False)
    assert jobs == [] and tr.repeats == 5 and tr.summary()["repeats"] == 5
    moved = codec.Detection("cat", np.asarray(ORIGIN) + np.array([0.1, 0.0501, 0.0]), np.zeros(3), id="c")
    tr.advance(_table([moved], stamp=2.0), hint, jobs.append, False)
    assert len(jobs) == 1  # 0.1 mm is a change
    jobs.pop()()
    tr.advance(None, hint, jobs.append, False)
    assert tr.positions()[0][1] == pytest.approx(0.0501)
    relabelled = codec.Detection("chair", moved.position, np.zeros(3), id="c")
    tr.advance(_table([relabelled], stamp=2.1), hint, jobs.append, False)
    assert len(jobs) == 1


def test_a_goal_is_judged_on_the_detections_near_it_even_when_culled(planar_model_dir):
    tr, rt = _tracker(planar_model_dir)
    goal = np.array([0.25, 0.2])
    chair = codec.Detection("chair", np.asarray(ORIGIN) + np.array([0.25, 0.2, 0.0]), np.zeros(3), id="chair_at_goal")
    tr.advance(_table([chair]), PerceptionHint(tool=np.array([-0.05, -0.05])), None, False)
    assert tr.count == 0 and tr.summary()["culled"] == 1  # too far from the tool for this horizon
    claims = tr.goal_claims(goal, rt.weights.Q)
    assert [c.label for c in claims] == ["chair"] and claims[0].keepout == "tip"


# ---------------------------------------------------------------------------------------------- the inbox


class _Sample:
    def __init__(self, payload: bytes):
        self.payload = self

        def to_bytes():
            return payload

        self.to_bytes = to_bytes


def test_a_message_beyond_max_detections_is_truncated_with_a_counted_warning(caplog):
    inbox = Inbox("PSM1_base", max_detections=100)
    dets = tuple(codec.Detection("cat", [0.01 * i, 0.0, -0.1], np.zeros(3), id=f"o{i}") for i in range(250))
    payload = codec.encode_detections(codec.DetectionArray(dets, 1.7e9, "PSM1_base"))
    with caplog.at_level(logging.WARNING, logger="wary.service"):
        inbox.on_obstacles(_Sample(payload))
    sample = inbox.snapshot().obstacles
    assert isinstance(sample, DetectionsSample) and len(sample.as_table()) == 100
    assert sample.as_table().total == 250 and sample.as_table().ids[-1] == "o99"
    assert (inbox.truncated_messages, inbox.truncated_detections) == (1, 150)
    assert any("more than --max-detections 100" in r.getMessage() for r in caplog.records)
    assert inbox.dropped.snapshot()["obstacles"] == 0  # truncated, not dropped


# ---------------------------------------------------------------------------------------------- the controller


def test_the_check_stops_for_a_near_obstacle_hidden_among_300_far_ones(planar_model_dir):
    loop = Loop(planar_model_dir, [0.0, 0.0])
    lim = loop.ctl.runtime.limits
    far = far_detections(lim.lower, lim.upper, 300, np.random.default_rng(4), plane_origin=ORIGIN)
    loop.set_detections(far)
    loop.send_goal([0.2, 0.0])
    loop.run(3.0, lambda lp: lp.ctl.motion is not None and lp.ctl.motion.progress > 0.3)
    assert loop.ctl.state == State.MOVING
    before = loop.ctl.tracker.summary()
    assert (before["in_check"], before["in_solver"], before["culled"]) == (0, 0, 300)  # none reaches the plan
    tool = loop.path[-1]
    ahead = loop.frame.to_base(tool + np.array([0.012, 0.0]))
    loop.set_detections([*far[:200], codec.Detection("chair", ahead, np.zeros(3), id="in_the_way"), *far[200:]])
    loop.run(0.1, lambda lp: "protective stop" in lp.ctl.reason)
    assert "protective stop" in loop.ctl.reason and "'chair'" in loop.ctl.reason
    c = loop.ctl.tracker.summary()
    assert (c["read"], c["in_check"]) == (301, 1) and "in_the_way" in loop.ctl.tracker.keys


def test_a_solver_term_must_reach_near_the_plan(planar_model_dir):
    """Within the horizon's reach is not enough for the solver: the term must reach PLAN_SLACK of the plan."""
    from wary.controller.service.perception import PLAN_SLACK

    tr, _ = _tracker(planar_model_dir)
    plan = np.column_stack([np.linspace(0.0, 0.1, 31), np.zeros(31)])
    info = tr.builder._info("cat")
    radius = info.body + info.keepout + info.influence  # what the cat's term reaches, m
    dets = [codec.Detection("cat", np.asarray(ORIGIN) + np.array([0.0, -(radius + f * PLAN_SLACK), 0.0]), np.zeros(3),
                            id=f"cat{k}") for k, f in enumerate((0.5, 1.5))]
    tr.advance(_table(dets), PerceptionHint(tool=plan[0], plan=plan), None, False)
    assert radius + 1.5 * PLAN_SLACK < tr.builder.reach + radius  # both within the horizon's reach
    assert [tr.keys[r] for r in tr.scene.solver_rows] == ["cat0"]
    c = tr.summary()  # both within reach of the check all the same
    assert (c["in_solver"], c["in_check"], c["culled"]) == (1, 2, 0)
