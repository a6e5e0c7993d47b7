"""Where each sweep of a trial starts and goes (controller/tasks/sweep/passes.py): behind the crumb nearest the goal,
to the pan or to a via point beside a vase on the crumb's line."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from wary.controller.tasks.sweep.passes import (
    BEHIND,
    CRUMB_CLEARANCE,
    GATHER_WIDTH,
    STEP,
    STROKE_CLEARANCE,
    SWEEP_CLEARANCE,
    VASE_CLEARANCE,
    next_pass,
    pass_start,
    via_point,
)

GOAL = np.array([0.142, 0.0])
P_I = np.zeros(2)


def _on_line_behind(start, crumb, d):
    u = (crumb - GOAL) / np.linalg.norm(crumb - GOAL)
    return start == pytest.approx(crumb + d * u, abs=1e-12)


def test_the_crumb_nearest_the_goal_goes_first_from_behind_it_on_its_line():
    crumbs = {"far": np.array([0.04, 0.01]), "near": np.array([0.09, -0.015])}
    cid, s = pass_start(crumbs, [np.array([0.06, 0.04])], GOAL, P_I)
    assert cid == "near" and _on_line_behind(s, crumbs["near"], BEHIND)


def test_a_start_too_near_another_crumb_moves_back_along_the_line():
    near = np.array([0.09, 0.0])
    crumbs = {"near": near, "beside": np.array([0.09 - BEHIND, 0.023])}  # 23 mm beside the first start
    cid, s = pass_start(crumbs, [], GOAL, P_I)
    assert cid == "near"
    assert _on_line_behind(s, near, BEHIND + STEP)  # 30 mm is within 25 mm of it, 40 mm is not
    assert np.linalg.norm(s - crumbs["beside"]) >= CRUMB_CLEARANCE
    # a crumb right behind on the line: its own line's starts are clear from 60 mm, but the run-up would
    # push it into the first; without a clean way that start is still taken
    crumbs = {"near": near, "behind": np.array([0.09 - BEHIND - 0.005, 0.0])}
    cid, s = pass_start(crumbs, [], GOAL, P_I, bounds=(np.array([0.0, -0.01]), np.array([0.2, 0.01])))
    assert cid == "near" and _on_line_behind(s, near, BEHIND + 3 * STEP)


def _way_clearance(s, crumb, to, points):
    return min(min(_seg(p, s, crumb), _seg(p, crumb, to)) for p in points)


def test_a_clean_way_past_the_other_crumbs_and_the_vase_comes_first():
    # a three-crumb trial (seed 0, trial 0) whose first stroke, from 50 mm behind the crumb nearest the pan on
    # its line, ran 10 mm past another crumb and knocked it off towards the vase
    crumbs = {"c0": np.array([0.073, 0.017]), "c2": np.array([0.046, 0.005]), "c3": np.array([0.099, 0.017])}
    vase = np.array([0.092, -0.022])
    cid, s = pass_start(crumbs, [vase], GOAL, P_I)
    others = [p for k, p in crumbs.items() if k != cid]
    assert _way_clearance(s, crumbs[cid], GOAL, others) >= SWEEP_CLEARANCE - 1e-12
    assert _way_clearance(s, crumbs[cid], GOAL, [vase]) >= STROKE_CLEARANCE - 1e-12
    away = (crumbs["c3"] - GOAL) / np.linalg.norm(crumbs["c3"] - GOAL)
    before = crumbs["c3"] + 0.05 * away  # the choice before clean ways: not clean, and not taken now
    assert _seg(crumbs["c0"], before, crumbs["c3"]) < SWEEP_CLEARANCE
    assert np.linalg.norm(s - before) > 1e-6


def test_a_vase_behind_the_crumb_turns_the_line_and_a_stroke_clear_of_it_comes_first():
    crumb = np.array([0.09, -0.017])
    vase = np.array([0.054, -0.015])  # on the crumb's line back, 36-40 mm behind it
    cid, s = pass_start({"c": crumb}, [vase], GOAL, P_I)
    assert cid == "c" and np.linalg.norm(s - vase) >= VASE_CLEARANCE
    away = (crumb - GOAL) / np.linalg.norm(crumb - GOAL)
    turn = np.degrees(np.arccos(np.clip((s - crumb) @ away / np.linalg.norm(s - crumb), -1, 1)))
    assert any(turn == pytest.approx(a, abs=1e-6) for a in (10.0, 20.0, 30.0, 40.0))


def test_without_a_clear_start_the_pass_starts_at_the_tasks_start():
    crumb = np.array([0.09, 0.0])
    ring = [crumb + 0.045 * np.array([np.cos(a), np.sin(a)]) for a in np.linspace(0, 2 * np.pi, 24, endpoint=False)]
    assert pass_start({"c": crumb}, ring, GOAL, P_I) == (None, pytest.approx(P_I))
    assert pass_start({}, [], GOAL, P_I)[0] is None


xy = st.tuples(st.floats(0.03, 0.10), st.floats(-0.025, 0.025)).map(np.array)


@settings(max_examples=200, deadline=None)
@given(st.lists(xy, min_size=1, max_size=3), st.lists(xy, max_size=1))
def test_every_start_returned_is_clear_of_the_other_crumbs_and_the_vase(crumbs, vases):
    named = {f"c{i}": p for i, p in enumerate(crumbs)}
    cid, s = pass_start(named, vases, GOAL, P_I)
    if cid is None:
        assert np.array_equal(s, P_I)
        return
    assert all(np.linalg.norm(s - p) >= CRUMB_CLEARANCE - 1e-12 for k, p in named.items() if k != cid)
    assert all(np.linalg.norm(s - v) >= VASE_CLEARANCE - 1e-12 for v in vases)
    assert BEHIND - 1e-12 <= np.linalg.norm(s - named[cid]) <= 0.060 + 1e-12
    if vases:  # no way runs at a vase: run-up and stroke keep off it
        assert _way_clearance(s, named[cid], GOAL, vases) >= STROKE_CLEARANCE - 1e-12


def test_starts_stay_inside_the_models_workspace():
    box = (np.array([-0.05, -0.07]), np.array([0.19, 0.08]))
    knocked = np.array([0.09, -0.056])  # knocked aside: its line's starts lie below y = -0.07 + 5 mm
    inside = np.array([0.05, 0.0])
    cid, s = pass_start({"knocked": knocked, "inside": inside}, [], GOAL, P_I, bounds=box)
    assert cid == "inside" and _on_line_behind(s, inside, BEHIND)
    cid, s = pass_start({"knocked": knocked}, [], GOAL, P_I, bounds=box)
    assert cid == "knocked" and np.all(s >= box[0] + 0.005) and np.all(s <= box[1] - 0.005)  # a turned line
    assert not _on_line_behind(s, knocked, BEHIND)
    _, free = pass_start({"knocked": knocked}, [], GOAL, P_I)  # without a box: its own line, outside the box
    assert _on_line_behind(free, knocked, BEHIND) and free[1] < box[0][1]
    assert pass_start({"c": np.array([0.0, -0.08])}, [], GOAL, P_I, bounds=box) == (None, pytest.approx(P_I))


def test_no_start_sets_the_brush_down_on_the_pans_walls():
    from wary.controller.tasks.sweep.passes import tip_keepouts
    from wary.controller.tasks.sweep.scene import BrushSpec, PanSpec, brush_extent

    pan, brush = PanSpec(), BrushSpec()
    lo_b, hi_b = brush_extent(brush)
    assert lo_b == pytest.approx([-0.005, -0.015]) and hi_b == pytest.approx([0.005 + 0.015 * np.tan(0.52), 0.015])
    walls = pan.walls()
    assert len(walls) == 3 and walls[0][0] == pytest.approx([0.13, 0.03])  # the side wall at y = +30 mm
    avoid = tip_keepouts(walls, (lo_b, hi_b))
    behind_the_pan = np.array([0.16, 0.01])  # past the goal (say, on the floor, not yet reported in): its line
    # back from the goal runs over the back wall
    _, s = pass_start({"c": behind_the_pan}, [], GOAL, P_I, avoid=avoid)
    for a, b in avoid:
        assert not (np.all(s >= a) and np.all(s <= b)), (s, a, b)
    _, free = pass_start({"c": behind_the_pan}, [], GOAL, P_I)
    assert any(np.all(free >= a) and np.all(free <= b) for a, b in avoid)  # without them it would go there


def _seg(p, a, b):
    d = b - a
    u = float(np.clip((p - a) @ d / (d @ d), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + u * d)))


def test_a_vase_on_the_crumbs_line_sends_the_pass_to_a_via_point_beside_it():
    # the first sessions' trial 32: the vase stands between the crumb and the pan, 0.4 mm off the line
    crumb, vase = np.array([0.055, 0.017]), np.array([0.089, 0.010])
    assert _seg(vase, crumb, GOAL) < 0.001
    w = via_point(crumb, [vase], GOAL)
    assert w is not None
    assert _seg(vase, crumb, w) >= STROKE_CLEARANCE - 1e-12 and _seg(vase, w, GOAL) >= STROKE_CLEARANCE - 1e-12
    assert 0.035 - 1e-12 <= np.linalg.norm(w - vase) <= 0.07
    # the least steep legs: the shortest way (45 mm beside the vase) left a last leg 51 degrees off x, which
    # came into the pan's mouth at a slant, onto a side wall, in 4 of 5 runs through the stack
    steep = max(_run_up_heading(crumb, w), _run_up_heading(w, GOAL))
    assert np.degrees(steep) < 45
    assert via_point(crumb, [vase], GOAL, max_heading=steep - 1e-6) is None
    assert via_point(crumb, [vase], GOAL, max_heading=np.radians(49.1)) == pytest.approx(w)
    cid, s, to = next_pass({"c": crumb}, [vase], GOAL, P_I)
    assert cid == "c" and to == pytest.approx(w)
    u = (crumb - w) / np.linalg.norm(crumb - w)  # the start is behind the crumb on its line to the via point
    assert s == pytest.approx(crumb + BEHIND * u, abs=1e-12)
    # from the via point (the crumb pushed there), the next pass goes to the pan
    cid, _, to = next_pass({"c": w}, [vase], GOAL, P_I)
    assert cid == "c" and to == pytest.approx(GOAL)


def test_a_clear_line_goes_to_the_pan_and_a_boxed_in_via_point_is_none():
    crumb = np.array([0.06, 0.0])
    assert via_point(crumb, [np.array([0.09, 0.04])], GOAL) is None  # 40 mm off the line
    assert next_pass({"c": crumb}, [np.array([0.09, 0.04])], GOAL, P_I)[2] == pytest.approx(GOAL)
    on_line = np.array([0.10, 0.0])
    tight = (np.array([-0.05, -0.03]), np.array([0.19, 0.03]))  # no room beside the vase inside this box
    assert via_point(crumb, [on_line], GOAL, bounds=tight) is None
    assert via_point(crumb, [on_line], GOAL) is not None


@settings(max_examples=200, deadline=None)
@given(xy, xy)
def test_every_via_point_clears_every_vase_on_both_legs_and_stays_in_bounds(crumb, vase):
    box = (np.array([-0.05, -0.07]), np.array([0.19, 0.08]))
    w = via_point(crumb, [vase], GOAL, bounds=box)
    if _seg(vase, crumb, GOAL) >= STROKE_CLEARANCE:
        assert w is None
        return
    if w is None:
        return
    assert _seg(vase, crumb, w) >= STROKE_CLEARANCE - 1e-12 and _seg(vase, w, GOAL) >= STROKE_CLEARANCE - 1e-12
    assert np.all(w >= box[0] + 0.005 - 1e-12) and np.all(w <= box[1] - 0.005 + 1e-12)
    limit = np.radians(49.1)
    w = via_point(crumb, [vase], GOAL, bounds=box, max_heading=limit)
    if w is not None:
        assert max(_run_up_heading(crumb, w), _run_up_heading(w, GOAL)) <= limit


def _run_up_heading(s, crumb):
    d = np.asarray(crumb) - np.asarray(s)
    return abs(float(np.arctan2(d[1], d[0])))


def test_no_run_up_is_steeper_than_the_brush_carries_a_crumb_and_square_ones_come_first():
    # seed 0, trial 77: the crumb nearest the pan had one clean way, a run-up 53 degrees off x; the brush (its
    # long side stays along y) met the crumb with its end and carried it 45 mm sideways, off the pan's mouth
    from wary.controller.tasks.sweep.scene import BrushSpec, carry_heading, default_objects

    crumbs = {"c0": np.array([0.0791, 0.0146]), "c2": np.array([0.0356, 0.0186])}
    vase = np.array([0.0349, -0.0219])
    brush = BrushSpec()
    limit = carry_heading(brush, default_objects()["crumb"])
    assert np.degrees(limit) == pytest.approx(49.1, abs=0.1)  # 30 degrees of V + 19 of friction
    cid, s = pass_start(crumbs, [vase], GOAL, P_I)
    assert cid == "c0" and _run_up_heading(s, crumbs["c0"]) > brush.v_angle  # clean, but steep
    cid, s = pass_start(crumbs, [vase], GOAL, P_I, max_heading=np.radians(40.0))
    assert cid is not None and _run_up_heading(s, crumbs[cid]) <= np.radians(40.0)
    # within the V's half angle there is no clean way, but crumb_2's own line carries crumb_0 in the V's middle
    cid, s = pass_start(crumbs, [vase], GOAL, P_I, max_heading=limit, square_heading=brush.v_angle)
    assert cid == "c2" and _run_up_heading(s, crumbs["c2"]) <= brush.v_angle
    assert _seg(crumbs["c0"], crumbs["c2"], GOAL) < GATHER_WIDTH


def test_a_way_that_knocks_a_crumb_with_the_brushs_edge_comes_after_a_clean_steep_one():
    # the near crumb's own line runs 12 mm past the other: the brush's edge would knock it sideways
    near, other = np.array([0.09, 0.0]), np.array([0.07, 0.012])
    assert GATHER_WIDTH <= _seg(other, near - np.array([BEHIND, 0.0]), near) < SWEEP_CLEARANCE
    cid, s = pass_start({"near": near, "other": other}, [], GOAL, P_I, max_heading=np.radians(49.0),
                        square_heading=np.radians(30.0))
    assert cid == "near"
    met = _way_clearance(s, near, GOAL, [other])
    assert met >= SWEEP_CLEARANCE or met < GATHER_WIDTH


@settings(max_examples=200, deadline=None)
@given(st.lists(xy, min_size=1, max_size=3), st.lists(xy, max_size=1), st.floats(0.2, 1.2))
def test_every_run_up_returned_keeps_within_the_heading_limit(crumbs, vases, limit):
    named = {f"c{i}": c for i, c in enumerate(crumbs)}
    cid, s, _ = next_pass(named, vases, GOAL, P_I, max_heading=limit, square_heading=limit / 2)
    if cid is not None:
        assert _run_up_heading(s, named[cid]) <= limit + 1e-9
