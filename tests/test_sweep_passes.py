"""Where each sweep of a trial starts (controller/tasks/sweep/passes.py): behind the crumb nearest the goal."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from wary.controller.tasks.sweep.passes import (
    BEHIND,
    CRUMB_CLEARANCE,
    STEP,
    VASE_CLEARANCE,
    pass_start,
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
    crumbs = {"near": near, "behind": np.array([0.09 - BEHIND - 0.005, 0.0])}  # 5 mm from the first start
    cid, s = pass_start(crumbs, [], GOAL, P_I)
    assert cid == "near"
    assert _on_line_behind(s, near, BEHIND + 3 * STEP)  # 30, 40 and 50 mm are within 25 mm of it, 60 mm is not
    assert np.linalg.norm(s - crumbs["behind"]) >= CRUMB_CLEARANCE


def test_a_vase_behind_the_crumb_turns_the_line_and_a_stroke_clear_of_it_comes_first():
    crumb = np.array([0.09, -0.017])
    vase = np.array([0.054, -0.015])  # on the crumb's line back, 36-40 mm behind it
    cid, s = pass_start({"c": crumb}, [vase], GOAL, P_I)
    assert cid == "c" and np.linalg.norm(s - vase) >= VASE_CLEARANCE
    away = (crumb - GOAL) / np.linalg.norm(crumb - GOAL)
    turn = np.degrees(np.arccos(np.clip((s - crumb) @ away / np.linalg.norm(s - crumb), -1, 1)))
    assert turn == pytest.approx(20.0, abs=1e-6) or turn == pytest.approx(40.0, abs=1e-6)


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
    cid, s = pass_start({"c": behind_the_pan}, [], GOAL, P_I, avoid=avoid)
    for a, b in avoid:
        assert not (np.all(s >= a) and np.all(s <= b)), (s, a, b)
    _, free = pass_start({"c": behind_the_pan}, [], GOAL, P_I)
    assert any(np.all(free >= a) and np.all(free <= b) for a, b in avoid)  # without them it would go there
