"""Path metrics: known values on simple cases and metric properties (hypothesis)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from wary.controller.base.errors import ArrayCheckError
from wary.controller.skill.metrics import (
    arc_length_resample,
    discrete_frechet,
    dtw_distance,
    rms_distance,
)


def paths(max_len=8, dim=2):
    n = st.integers(1, max_len)
    return n.flatmap(
        lambda k: arrays(np.float64, (k, dim), elements=st.floats(-10, 10, width=32))
    )


def brute_dp(a, b, combine):
    n, p = len(a), len(b)
    d = np.full((n, p), np.inf)
    for i in range(n):
        for j in range(p):
            c = np.linalg.norm(a[i] - b[j])
            if i == 0 and j == 0:
                d[i, j] = c
                continue
            best = min(
                d[i - 1, j] if i else np.inf,
                d[i, j - 1] if j else np.inf,
                d[i - 1, j - 1] if i and j else np.inf,
            )
            d[i, j] = c + best if combine == "sum" else max(c, best)
    return d[-1, -1]


def test_arc_length_resample_of_an_l_shape():
    x = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    got = arc_length_resample(x, 5)
    want = np.array([[0, 0], [0.5, 0], [1, 0], [1, 0.5], [1, 1]], dtype=float)
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_arc_length_resample_ignores_sampling_density():
    dense = np.column_stack([np.linspace(0, 1, 7) ** 3, np.zeros(7)])
    np.testing.assert_allclose(
        arc_length_resample(dense, 11)[:, 0], np.linspace(0, 1, 11), atol=1e-12
    )


def test_arc_length_resample_of_a_point_repeats_it():
    got = arc_length_resample(np.array([[2.0, 3.0], [2.0, 3.0]]), 4)
    np.testing.assert_array_equal(got, np.tile([2.0, 3.0], (4, 1)))


def test_known_values():
    a = np.array([[0.0, 0.0], [1.0, 0.0]])
    b = a + np.array([0.0, 1.0])
    assert rms_distance(a, b) == pytest.approx(1.0)
    assert discrete_frechet(a, b) == pytest.approx(1.0)
    assert dtw_distance(a, b) == pytest.approx(2.0)
    # one point against two: DTW must match it to both
    assert dtw_distance([[0.0, 0.0]], [[1.0, 0.0], [2.0, 0.0]]) == pytest.approx(3.0)
    assert discrete_frechet([[0.0, 0.0]], [[1.0, 0.0], [2.0, 0.0]]) == pytest.approx(2.0)
    # a repeated sample costs DTW nothing and leaves Fréchet alone
    c = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]])
    assert dtw_distance(a, c) == 0.0
    assert discrete_frechet(a, c) == 0.0


def test_rms_distance_is_blind_to_speed_but_not_to_shape():
    s = np.linspace(0, 1, 50)
    line = np.column_stack([s, 0 * s])
    slow_start = np.column_stack([s**2, 0 * s])
    assert rms_distance(line, slow_start) < 1e-12
    assert rms_distance(line, line * [1.0, 0.0] + [0.0, 0.3]) == pytest.approx(0.3)


def test_dimension_mismatch_is_rejected():
    with pytest.raises(ArrayCheckError):
        dtw_distance(np.zeros((3, 2)), np.zeros((3, 3)))


@given(paths(), paths())
def test_dp_matches_brute_force(a, b):
    assert dtw_distance(a, b) == pytest.approx(brute_dp(a, b, "sum"), rel=1e-9, abs=1e-9)
    assert discrete_frechet(a, b) == pytest.approx(brute_dp(a, b, "max"), rel=1e-9, abs=1e-9)


@given(paths(), paths())
def test_symmetry(a, b):
    assert dtw_distance(a, b) == pytest.approx(dtw_distance(b, a), rel=1e-12, abs=1e-12)
    assert discrete_frechet(a, b) == pytest.approx(discrete_frechet(b, a), rel=1e-12, abs=1e-12)
    assert rms_distance(a, b) == pytest.approx(rms_distance(b, a), rel=1e-12, abs=1e-12)


@given(paths(dim=3))
def test_zero_on_identical_paths(a):
    assert dtw_distance(a, a) == 0.0
    assert discrete_frechet(a, a) == 0.0
    assert rms_distance(a, a) == pytest.approx(0.0, abs=1e-9)


@given(paths(), paths())
def test_frechet_bounds(a, b):
    f = discrete_frechet(a, b)
    ends = max(np.linalg.norm(a[0] - b[0]), np.linalg.norm(a[-1] - b[-1]))
    pair_max = max(np.linalg.norm(p - q) for p in a for q in b)
    assert ends - 1e-9 <= f <= pair_max + 1e-9
    # DTW sums the costs along a warping path, Fréchet takes the largest along the best one
    assert dtw_distance(a, b) >= f - 1e-9


@given(paths(), paths(), paths())
def test_frechet_triangle_inequality(a, b, c):
    assert discrete_frechet(a, c) <= discrete_frechet(a, b) + discrete_frechet(b, c) + 1e-9
