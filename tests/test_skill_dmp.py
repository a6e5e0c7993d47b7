"""DMP: reproduction, goal reaching, the similarity goal-change correction, serialisation."""

import math

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from wary.controller.base.errors import ArrayCheckError, InputError
from wary.controller.skill.base import SkillModel
from wary.controller.skill.dmp import DMP
from wary.controller.skill.frames import rotation_between, similarity_between
from wary.controller.skill.kinds import skill_from_dict

DURATION = 2.0
DT = 0.01


def demo(dim=2, n=300):
    """A curved reach that starts and ends at rest (minimum-jerk timing), ~0.1 m long."""
    t = np.linspace(0.0, DURATION, n)
    p = t / DURATION
    s = 10 * p**3 - 15 * p**4 + 6 * p**5
    cols = [0.1 * s, 0.04 * np.sin(np.pi * s), 0.02 * np.sin(2 * np.pi * s)]
    return t, np.column_stack(cols[:dim]) + 0.3


def interp(t_new, t, x):
    return np.column_stack([np.interp(t_new, t, x[:, j]) for j in range(x.shape[1])])


@pytest.fixture(scope="module")
def fitted2():
    t, x = demo(2)
    return t, x, DMP.fit(t, x)


@pytest.fixture(scope="module")
def fitted3():
    t, x = demo(3)
    return t, x, DMP.fit(t, x)


def best_similarity_residual(a, b):
    """Max residual of the least-squares similarity (Umeyama) that maps point set a onto b."""
    ma, mb = a.mean(0), b.mean(0)
    a0, b0 = a - ma, b - mb
    u, sig, vt = np.linalg.svd(b0.T @ a0)
    d = np.ones(a.shape[1])
    d[-1] = np.sign(np.linalg.det(u @ vt))
    r = u @ np.diag(d) @ vt
    c = (sig * d).sum() / (a0**2).sum()
    return np.abs(b0 - c * a0 @ r.T).max()


@pytest.mark.parametrize("fixture", ["fitted2", "fitted3"])
def test_reproduces_training_trajectory(fixture, request):
    t, x, dmp = request.getfixturevalue(fixture)
    r = dmp.rollout(x[0], x[-1], DURATION, DT)
    assert r.x.shape == (201, x.shape[1]) and r.v.shape == r.x.shape
    np.testing.assert_allclose(r.t, np.arange(201) * DT)
    np.testing.assert_allclose(r.x, interp(r.t, t, x), atol=5e-5)
    assert np.linalg.norm(r.x[-1] - x[-1]) < 1e-4
    assert np.linalg.norm(r.v[-1]) < 1e-3


def test_rollout_is_timed_by_duration(fitted2):
    _, x, dmp = fitted2
    slow = dmp.rollout(x[0], x[-1], 2 * DURATION, DT)
    fast = dmp.rollout(x[0], x[-1], DURATION, DT)
    np.testing.assert_allclose(slow.x[::2], fast.x, atol=1e-6)
    np.testing.assert_allclose(2 * slow.v[::2], fast.v, atol=1e-5)


goal_offsets = st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)).filter(
    lambda g: math.hypot(*g) > 0.01
)


@given(goal_offsets, st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))
def test_reaches_a_new_goal(fitted2, offset, sx, sy):
    _, _, dmp = fitted2
    start = np.array([sx, sy])
    goal = start + np.array(offset)
    r = dmp.rollout(start, goal, DURATION, DT)
    np.testing.assert_allclose(r.x[0], start)
    assert np.linalg.norm(r.x[-1] - goal) < 1e-3
    assert np.linalg.norm(r.v[-1]) < 1e-2


@given(st.floats(-math.pi, math.pi), st.floats(0.2, 3.0))
def test_new_goal_rotates_and_scales_the_shape_2d(fitted2, angle, scale):
    _, x, dmp = fitted2
    c, s = math.cos(angle), math.sin(angle)
    m = scale * np.array([[c, -s], [s, c]])
    start = np.array([0.05, -0.02])
    goal = start + m @ (x[-1] - x[0])
    ref = dmp.rollout(x[0], x[-1], DURATION, DT).x
    new = dmp.rollout(start, goal, DURATION, DT).x
    np.testing.assert_allclose(new, start + (ref - x[0]) @ m.T, atol=1e-9)


@settings(max_examples=30)
@given(
    st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)).filter(
        lambda g: math.dist(g, (0, 0, 0)) > 0.02
    )
)
def test_new_goal_gives_a_similar_shape_3d(fitted3, offset):
    _, x, dmp = fitted3
    ref = dmp.rollout(x[0], x[-1], DURATION, DT).x
    start = np.array([0.1, 0.2, -0.1])
    new = dmp.rollout(start, start + np.array(offset), DURATION, DT).x
    ratio = np.linalg.norm(offset) / np.linalg.norm(x[-1] - x[0])
    assert best_similarity_residual(ref, new) < 1e-9 * max(1.0, ratio)
    # and it is a similarity with the right scale: lengths grow by |new span| / |old span|
    length = lambda p: np.linalg.norm(np.diff(p, axis=0), axis=1).sum()  # noqa: E731
    assert length(new) == pytest.approx(ratio * length(ref), rel=1e-9)


def test_translating_start_and_goal_translates_the_path(fitted3):
    _, x, dmp = fitted3
    shift = np.array([0.2, -0.1, 0.05])
    a = dmp.rollout(x[0], x[-1], DURATION, DT).x
    b = dmp.rollout(x[0] + shift, x[-1] + shift, DURATION, DT).x
    np.testing.assert_allclose(b, a + shift, atol=1e-12)


def test_without_the_correction_the_shape_is_not_scaled():
    t, x = demo(2)
    plain = DMP.fit(t, x, goal_scaling="none")
    scaled = DMP.fit(t, x)
    goal = x[0] + 3.0 * (x[-1] - x[0])
    a = plain.rollout(x[0], goal, DURATION, DT).x
    b = scaled.rollout(x[0], goal, DURATION, DT).x
    ref = scaled.rollout(x[0], x[-1], DURATION, DT).x
    np.testing.assert_allclose(b, x[0] + 3.0 * (ref - x[0]), atol=1e-9)
    assert np.abs(a - b).max() > 0.05


def test_degenerate_demo_with_start_equal_goal_is_translated():
    t = np.linspace(0, 1, 200)
    p = 10 * t**3 - 15 * t**4 + 6 * t**5
    loop = np.column_stack([0.05 * (1 - np.cos(2 * np.pi * p)), 0.05 * np.sin(2 * np.pi * p)])
    dmp = DMP.fit(t, loop)
    ref = dmp.rollout(loop[0], loop[-1], 1.0, 0.01)
    shift = np.array([1.0, 2.0])
    moved = dmp.rollout(loop[0] + shift, loop[-1] + shift, 1.0, 0.01)
    np.testing.assert_allclose(moved.x, ref.x + shift, atol=1e-12)
    assert np.ptp(ref.x[:, 0]) > 0.09  # the loop is still there
    # a goal away from the start on a loop demo still ends at the goal (shape only translated)
    off = dmp.rollout(loop[0], loop[0] + [0.02, 0.0], 1.0, 0.01)
    assert np.linalg.norm(off.x[-1] - (loop[0] + [0.02, 0.0])) < 1e-3


def test_new_goal_equal_to_new_start_stays_put(fitted2):
    _, _, dmp = fitted2
    p = np.array([0.4, 0.4])
    r = dmp.rollout(p, p, DURATION, DT)
    np.testing.assert_allclose(r.x, np.tile(p, (r.x.shape[0], 1)), atol=1e-12)


@given(
    st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)),
    st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)),
)
def test_rotation_between_maps_direction(a, b):
    a, b = np.array(a), np.array(b)
    if np.linalg.norm(a) < 1e-3 or np.linalg.norm(b) < 1e-3:
        return
    r = rotation_between(a, b)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-9)
    assert np.linalg.det(r) == pytest.approx(1.0)
    np.testing.assert_allclose(r @ (a / np.linalg.norm(a)), b / np.linalg.norm(b), atol=1e-9)


def test_rotation_between_opposite_directions():
    a = np.array([0.0, 0.0, 1.0])
    r = rotation_between(a, -a)
    np.testing.assert_allclose(r @ a, -a, atol=1e-12)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    s = similarity_between(np.array([1.0, 0.0]), np.array([0.0, 2.0]), 1e-9)
    np.testing.assert_allclose(s, [[0.0, -2.0], [2.0, 0.0]], atol=1e-12)


@pytest.mark.parametrize("fixture", ["fitted2", "fitted3"])
def test_dict_round_trip(fixture, request):
    _, x, dmp = request.getfixturevalue(fixture)
    d = yaml.safe_load(yaml.safe_dump(dmp.to_dict()))
    back = skill_from_dict(d)
    assert isinstance(back, DMP) and isinstance(back, SkillModel)
    goal = x[-1] + 0.05
    np.testing.assert_allclose(
        back.rollout(x[0], goal, 1.5, DT).x, dmp.rollout(x[0], goal, 1.5, DT).x, atol=1e-12
    )
    assert back.to_dict() == dmp.to_dict()


def test_from_dict_errors_name_the_field(fitted2):
    good = fitted2[2].to_dict()
    with pytest.raises(InputError, match="weights"):
        DMP.from_dict({**good, "weights": [[1.0, 2.0, 3.0]]})
    with pytest.raises(InputError, match="unknown"):
        DMP.from_dict({**good, "colour": "red"})
    missing = dict(good)
    del missing["alpha"]
    with pytest.raises(InputError, match="alpha"):
        DMP.from_dict(missing)
    with pytest.raises(ValueError, match="kind"):
        skill_from_dict({**good, "kind": "promp"})


def test_input_checks(fitted2):
    t, x, dmp = fitted2
    with pytest.raises(ArrayCheckError):
        DMP.fit(t[::-1], x)
    with pytest.raises(ArrayCheckError):
        DMP.fit(t, x[:, :1])
    with pytest.raises(ArrayCheckError):
        dmp.rollout(np.zeros(3), np.ones(2), 1.0, 0.01)
    with pytest.raises(ArrayCheckError):
        dmp.rollout(np.zeros(2), np.ones(2), 0.001, 0.01)
    with pytest.raises(ArrayCheckError):
        dmp.rollout(np.zeros(2), np.array([np.nan, 0.0]), 1.0, 0.01)


def test_duration_not_a_multiple_of_dt_is_rounded(fitted2):
    _, x, dmp = fitted2
    r = dmp.rollout(x[0], x[-1], 1.234, 0.01)
    assert r.t.shape == (124,) and r.t[-1] == pytest.approx(1.23)
    assert np.linalg.norm(r.x[-1] - x[-1]) < 1e-3


def test_motionless_demo_stays_put():
    t = np.linspace(0.0, 1.0, 50)
    x = np.tile([0.1, 0.2, 0.3], (50, 1))
    dmp = DMP.fit(t, x)
    r = dmp.rollout(x[0], x[0], 1.0, 0.01)
    np.testing.assert_allclose(r.x, np.tile(x[0], (101, 1)), atol=1e-12)
    # a goal elsewhere is simply reached: nothing to scale, the spring-damper does the rest
    goal = np.array([0.2, 0.2, 0.3])
    assert np.linalg.norm(dmp.rollout(x[0], goal, 1.0, 0.01).x[-1] - goal) < 1e-3
