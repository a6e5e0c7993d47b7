"""The sweep trials' pure parts: the placement rules, scoring from sim/objects, the summary."""

from __future__ import annotations

import numpy as np
import pytest
from wary.controller.formats.demonstrations import load_demo_dir
from wary.controller.tasks.sweep.passes import segment_distance_2d
from wary.controller.tasks.sweep.trials import (
    ObjectPlacement,
    demonstrated_places,
    demonstrated_region,
    draw_trials,
    sample_placements,
    sample_spread,
    score,
    summarise,
)

from tests.support.paths import ROOT

DEMOS = ROOT / "examples" / "sweep" / "demos"
OBJECTS = [("crumb_0", "crumb"), ("vase_1", "vase")]


def test_demonstrated_places_per_class():
    places = demonstrated_places(load_demo_dir(DEMOS))
    assert set(places) == {"crumb", "vase"}
    assert places["crumb"].shape == (6, 2) and places["vase"].shape == (6, 2)
    assert np.all(places["crumb"][:, 0] < places["vase"][:, 0].min())  # crumbs come first along the stroke


def test_placements_stay_near_demonstrated_ones_and_apart():
    places = demonstrated_places(load_demo_dir(DEMOS))
    rng = np.random.default_rng(3)
    for _ in range(200):
        pl = sample_placements(rng, OBJECTS, places, start=np.zeros(2), jitter=0.008, min_gap=0.035)
        assert [p.id for p in pl] == ["crumb_0", "vase_1"]
        for p in pl:
            assert np.min(np.linalg.norm(places[p.cls] - p.xy, axis=1)) <= 0.008 + 1e-12
            assert -np.pi <= p.yaw <= np.pi
        assert np.linalg.norm(pl[0].xy - pl[1].xy) >= 0.035
    # the same seed draws the same trials
    a = sample_placements(np.random.default_rng(5), OBJECTS, places, start=np.zeros(2))
    b = sample_placements(np.random.default_rng(5), OBJECTS, places, start=np.zeros(2))
    assert all(np.array_equal(p.xy, q.xy) and p.yaw == q.yaw for p, q in zip(a, b, strict=True))


def test_placements_need_demonstrations_of_each_class():
    with pytest.raises(ValueError, match="no demonstration shows an object of class 'vase'"):
        sample_placements(np.random.default_rng(0), OBJECTS, {"crumb": np.zeros((1, 2))}, start=np.zeros(2))
    with pytest.raises(ValueError, match="could not place"):
        sample_placements(np.random.default_rng(0), OBJECTS, {"crumb": np.zeros((1, 2)), "vase": np.zeros((1, 2))},
                          start=np.ones(2), jitter=0.0, max_draws=5)


def report(crumb_xy, in_pan, vase_xy, vase_touches):
    return {"objects": [
        {"id": "crumb_0", "class": "crumb", "position": [*crumb_xy, -0.166], "in_pan": in_pan, "touches": {"brush": 9}},
        {"id": "vase_1", "class": "vase", "position": [*vase_xy, -0.155], "in_pan": False, "touches": vase_touches},
    ]}


def to_plane(p):
    return np.asarray(p, float)[:, :2] - np.array([-0.065, 0.0])


PLACED = [ObjectPlacement("crumb_0", "crumb", np.array([0.04, 0.01]), 0.0),
          ObjectPlacement("vase_1", "vase", np.array([0.09, -0.02]), 0.0)]


def test_score_success_and_failures():
    ok = score(0, PLACED, report((0.085, 0.0), True, (0.025, -0.02), {}), to_plane, time_s=4.2,
               end_state="holding", tool_path=np.array([[0.0, 0.0], [0.09, 0.016]]))
    assert ok.success and ok.crumb_ok and ok.vase_contacts == 0
    assert ok.vase_displacement_m["vase_1"] == pytest.approx(0.0, abs=1e-9)
    assert ok.min_vase_distance_m == pytest.approx(0.036)
    assert ok.crumb_final["crumb_0"] == pytest.approx([0.15, 0.0])
    touched = score(1, PLACED, report((0.085, 0.0), True, (0.03, -0.02), {"brush": 3, "crumb_0": 2}), to_plane,
                    time_s=4.0, end_state="holding")
    assert not touched.success and touched.crumb_ok and touched.vase_contacts == 5
    assert touched.vase_displacement_m["vase_1"] == pytest.approx(0.005)
    missed = score(2, PLACED, report((0.05, 0.04), False, (0.025, -0.02), {}), to_plane, time_s=4.0,
                   end_state="stopped", end_reason="settled 9 mm from the goal")
    assert not missed.success and not missed.crumb_ok
    with pytest.raises(ValueError, match="does not report vase_1"):
        score(3, PLACED, {"objects": report((0, 0), True, (0, 0), {})["objects"][:1]}, to_plane, time_s=1.0,
              end_state="holding")
    s = summarise([ok, touched, missed])
    assert s["trials"] == 3 and s["crumb_in_pan"] == 2 and s["successes"] == 1
    assert s["trials_touching_vase"] == 1 and s["vase_contact_steps"] == 5
    assert s["vase_displacement_max_m"] == pytest.approx(0.005)
    assert s["end_states"] == {"holding": 2, "stopped": 1}
    assert ok.as_dict()["success"] is True


SCENE_OBJECTS = [("crumb_0", "crumb"), ("vase_1", "vase"), ("crumb_2", "crumb"), ("crumb_3", "crumb")]
GOAL = np.array([0.142, 0.0])


def test_the_spread_rule_places_one_to_three_crumbs_over_the_demonstrated_region_and_the_vase_off_their_lines():
    places = demonstrated_places(load_demo_dir(DEMOS))
    lo, hi = demonstrated_region(places)
    # the box spans both classes' demonstrated places: crumbs were shown before the vases along the stroke
    assert lo[0] == pytest.approx(places["crumb"][:, 0].min()) and hi[0] == pytest.approx(places["vase"][:, 0].max())
    trials = draw_trials(np.random.default_rng(4), "spread", 300, SCENE_OBJECTS, places, start=np.zeros(2), goal=GOAL)
    counts = {1: 0, 2: 0, 3: 0}
    crumb_beyond_a_vase = 0
    for pl in trials:
        assert [p.id for p in pl] == [i for i, _ in SCENE_OBJECTS]  # the scene's order
        used = [p for p in pl if p.cls == "crumb" and not p.parked]
        parked = [p for p in pl if p.parked]
        vase = next(p for p in pl if p.cls == "vase")
        counts[len(used)] += 1
        assert len(used) + len(parked) == 3 and not vase.parked
        for p in [*used, vase]:
            assert np.all(p.xy >= lo - 1e-12) and np.all(p.xy <= hi + 1e-12)
        for p in parked:  # put aside far from the stroke and the pan
            assert min(abs(p.xy[1]), np.linalg.norm(p.xy - GOAL)) >= 0.15
        for a in range(len(used)):
            for b in range(a):
                assert np.linalg.norm(used[a].xy - used[b].xy) >= 0.010 * (1 + np.sqrt(2)) - 1e-12
        for c in used:
            assert segment_distance_2d(vase.xy, c.xy, GOAL) >= 0.025 - 1e-12
            assert np.linalg.norm(vase.xy - c.xy) >= 0.035 - 1e-12
            # and off the run-up: where the brush is set down, 30 mm behind the crumb on its line from the goal
            away = (c.xy - GOAL) / np.linalg.norm(c.xy - GOAL)
            assert np.linalg.norm(vase.xy - (c.xy + 0.030 * away)) >= 0.040 - 1e-12
            crumb_beyond_a_vase += c.xy[0] > vase.xy[0]
    assert min(counts.values()) > 60, counts  # 1, 2 and 3 crumbs each about a third of the trials
    assert crumb_beyond_a_vase > 50  # harder than the demonstrations: crumbs past the vase, too
    again = draw_trials(np.random.default_rng(4), "spread", 300, SCENE_OBJECTS, places, start=np.zeros(2), goal=GOAL)
    assert all(np.array_equal(p.xy, q.xy) for a, b in zip(trials, again, strict=True)
               for p, q in zip(a, b, strict=True))


def test_the_demonstrated_rule_uses_the_first_crumb_and_puts_the_others_aside():
    places = demonstrated_places(load_demo_dir(DEMOS))
    pl = draw_trials(np.random.default_rng(3), "demonstrated", 1, SCENE_OBJECTS, places, start=np.zeros(2),
                     goal=GOAL)[0]
    first = sample_placements(np.random.default_rng(3), OBJECTS, places, start=np.zeros(2))
    assert [p.id for p in pl] == ["crumb_0", "vase_1", "crumb_2", "crumb_3"]
    assert np.array_equal(pl[0].xy, first[0].xy) and np.array_equal(pl[1].xy, first[1].xy)  # the old trials
    assert [p.parked for p in pl] == [False, False, True, True]
    with pytest.raises(ValueError, match="unknown placement rule 'anywhere'"):
        draw_trials(np.random.default_rng(3), "anywhere", 1, SCENE_OBJECTS, places, start=np.zeros(2), goal=GOAL)


def test_the_spread_rule_says_when_it_cannot_place():
    tiny = (np.array([0.05, 0.0]), np.array([0.052, 0.002]))  # no room for a vase off a crumb's line
    with pytest.raises(ValueError, match="could not place 1 crumb"):
        sample_spread(np.random.default_rng(0), [("crumb_0", "crumb"), ("vase_1", "vase")], tiny, start=np.zeros(2),
                      goal=GOAL, max_draws=20)
    with pytest.raises(ValueError, match="no crumb"):
        sample_spread(np.random.default_rng(0), [("vase_1", "vase")], tiny, start=np.zeros(2), goal=GOAL)


def test_a_parked_crumb_is_not_scored():
    parked = [*PLACED, ObjectPlacement("crumb_2", "crumb", np.array([-0.08, 0.15]), 0.0, parked=True)]
    doc = report((0.085, 0.0), True, (0.025, -0.02), {})
    doc["objects"].append({"id": "crumb_2", "class": "crumb", "position": [-0.145, 0.15, -0.166], "in_pan": False,
                           "touches": {}})
    res = score(0, parked, doc, to_plane, time_s=4.2, end_state="holding")
    assert res.crumbs_in_pan == {"crumb_0": True} and "crumb_2" not in res.placements and res.success
