"""Random scenes from the demonstrator through the pure planner: every clear goal reached, clearances kept.

The first ``SCENES`` cases of the campaign that ``bench/random_scenes.py`` runs in full (same
seed, same generator: :mod:`wary.sim.random_scenes`), with a model learned from the campaign's
training demonstrations (three classes). The bench prints the distributions; this test asserts:

* every goal clear of every keep-out is reached: the plan ends ``arrived``, within the goal
  tolerance (without the arrival fade the tool stops millimetres short in about one scene in six,
  also where the nearest obstacle is 6-7 cm from the goal);
* every goal inside a keep-out is rejected up front, naming the obstacle; every goal inside an
  obstacle's reach is reached, and the claim is reported;
* the learned responses on the way are unchanged by the fade (the closest approach to each
  obstacle on the way moves by less than 0.1 mm against the loop without it) and kept: an isolated
  obstacle (no other within both classes' clearances) is passed within 25 % of the clearance the
  demonstrator keeps from it in that scene.
"""

from __future__ import annotations

import numpy as np
import pytest
from wary.controller.learning.pipeline import learn
from wary.controller.model.files import read_model, write_model
from wary.controller.planning.plan import ARRIVED, REJECTED, catalogue_for, plan
from wary.controller.problem.arrival import GOAL_TOLERANCE
from wary.sim.random_scenes import RESPONSES, random_cases, training_demonstrations

# 46-57 s (its own model learned, 80 plans): make test-all; in make test every goal clear of a keep-out is
# reached in tests/test_arrival.py and tests/test_examples.py, a goal inside a keep-out or a reach in
# tests/test_service_control.py
pytestmark = pytest.mark.slow

SCENES = 40
NEAR_GOAL = 0.2  # as bench/random_scenes.py


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    out = tmp_path_factory.mktemp("campaign_model")
    write_model(out, learn(training_demonstrations()))
    model, catalogue = read_model(out), catalogue_for(out)
    cases = random_cases(SCENES, near_goal=NEAR_GOAL)
    runs = [(c, plan(model, c.scene(), catalogue), plan(model, c.scene(), catalogue, fade_time=0.0)) for c in cases]
    return model, runs


def on_the_way(case) -> range:
    """Indices of the obstacles placed on the way (not the one placed near the goal)."""
    return range(len(case.classes) - (1 if case.near_goal else 0))


def isolated(case, i: int) -> bool:
    mine = RESPONSES[case.classes[i]].clearance
    return all(np.linalg.norm(case.positions[i] - case.positions[j]) >= mine + RESPONSES[case.classes[j]].clearance
               for j in range(len(case.classes)) if j != i)


def test_the_campaign_covers_the_cases(campaign):
    model, runs = campaign
    assert set(model.classes) == set(RESPONSES)
    assert {n for c, _, _ in runs for n in c.classes} == set(RESPONSES)
    assert {len(c.classes) for c, _, _ in runs} >= {1, 2, 3}
    assert any(c.near_goal for c, _, _ in runs)
    assert any(r.outcome == REJECTED for _, r, _ in runs)  # a goal inside a keep-out
    assert any(r.claims and r.outcome == ARRIVED for _, r, _ in runs)  # a goal inside a reach
    # the mechanism matters on these scenes: without the fade some clear goals are missed
    assert sum(b.outcome != ARRIVED for _, r, b in runs if r.outcome != REJECTED) >= 1


def test_every_goal_clear_of_every_keep_out_is_reached(campaign):
    _, runs = campaign
    misses = [(c.index, r.outcome, r.reason) for c, r, _ in runs
              if r.outcome != REJECTED and not (r.arrived and r.goal_error <= GOAL_TOLERANCE)]
    assert misses == []
    for c, r, _ in runs:
        if r.outcome == REJECTED:
            assert any(k.keepout for k in r.claims) and "keep-out" in r.reason, (c.index, r.reason)
            assert r.reason.startswith("goal rejected: ")
        else:
            assert not any(k.keepout for k in r.claims)
            assert r.arrival_time is not None and r.arrival_time >= r.duration - 1e-9


def test_goals_inside_a_reach_are_reached_and_said(campaign):
    _, runs = campaign
    within = [(c, r) for c, r, _ in runs if r.claims and r.outcome != REJECTED]
    assert within
    for c, r in within:
        assert r.arrived and r.goal_error <= GOAL_TOLERANCE
        for k in r.claims:
            assert k.distance < k.kept and "will end that close" in k.describe()
            # the claim is about the obstacle placed near the goal, not one on the way
            assert k.index == len(c.classes) - 1 and c.near_goal


def test_the_learned_responses_on_the_way_are_unchanged_and_kept(campaign):
    _, runs = campaign
    moved, ratios = [], []
    for c, r, b in runs:
        if r.outcome == REJECTED:
            continue
        for i in on_the_way(c):
            moved.append(abs(r.clearances[i] - b.clearances[i]))
            if isolated(c, i):
                ratios.append(r.clearances[i] / c.clearances[i])
    assert max(moved) < 1e-4, max(moved)
    assert len(ratios) >= 20
    assert 0.75 <= min(ratios) and max(ratios) <= 1.25, (min(ratios), max(ratios))
