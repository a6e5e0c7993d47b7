"""DS-GMR: goal reaching, shape reproduction, new targets, serialisation."""

import math

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from wary.controller.base.errors import InputError
from wary.controller.skill.dsgmr import DSGMR
from wary.controller.skill.kinds import skill_from_dict
from wary.controller.skill.metrics import discrete_frechet, rms_distance

DURATION = 2.0
DT = 0.01


def demo(dim=2, n=400):
    t = np.linspace(0.0, DURATION, n)
    p = t / DURATION
    s = 10 * p**3 - 15 * p**4 + 6 * p**5
    cols = [0.1 * s, 0.05 * np.sin(np.pi * s), 0.02 * np.sin(2 * np.pi * s)]
    return t, np.column_stack(cols[:dim])


@pytest.fixture(scope="module")
def fitted():
    t, x = demo()
    return t, x, DSGMR.fit(t, x)


def test_reaches_the_goal_and_reproduces_the_shape(fitted):
    t, x, model = fitted
    r = model.rollout(x[0], x[-1], DURATION, DT)
    assert np.linalg.norm(r.x[-1] - x[-1]) < 1e-3
    assert np.linalg.norm(r.v[-1]) < 1e-2
    assert rms_distance(r.x, x) < 1e-3
    assert discrete_frechet(r.x, x[::2]) < 3e-3
    ref = np.column_stack([np.interp(r.t, t, x[:, j]) for j in range(2)])
    assert np.abs(r.x - ref).max() < 2e-3


@settings(max_examples=30)
@given(st.floats(-math.pi, math.pi), st.floats(0.3, 3.0))
def test_new_target_rotates_and_scales_the_shape(fitted, angle, scale):
    _, x, model = fitted
    c, s = math.cos(angle), math.sin(angle)
    m = scale * np.array([[c, -s], [s, c]])
    start = np.array([0.2, 0.1])
    goal = start + m @ (x[-1] - x[0])
    ref = model.rollout(x[0], x[-1], DURATION, DT).x
    new = model.rollout(start, goal, DURATION, DT)
    assert np.linalg.norm(new.x[-1] - goal) < 1e-3 * max(1.0, scale)
    np.testing.assert_allclose(new.x, start + (ref - x[0]) @ m.T, atol=1e-9)


def test_three_dimensional():
    t, x = demo(3)
    model = DSGMR.fit(t, x, n_components=10)
    goal = x[-1] + np.array([0.02, -0.03, 0.05])
    r = model.rollout(x[0], goal, 1.5, 0.005)
    assert r.x.shape == (301, 3)
    assert np.linalg.norm(r.x[-1] - goal) < 1e-3


def test_dict_round_trip(fitted):
    _, x, model = fitted
    back = skill_from_dict(yaml.safe_load(yaml.safe_dump(model.to_dict())))
    assert isinstance(back, DSGMR)
    goal = x[-1] + 0.03
    np.testing.assert_allclose(
        back.rollout(x[0], goal, 1.0, DT).x, model.rollout(x[0], goal, 1.0, DT).x, atol=1e-12
    )


def test_from_dict_rejects_bad_covariances(fitted):
    d = fitted[2].to_dict()
    with pytest.raises(InputError, match="covs"):
        DSGMR.from_dict({**d, "covs": d["covs"][:-1]})
    with pytest.raises(InputError, match="kind"):
        DSGMR.from_dict({**d, "kind": "dmp"})
