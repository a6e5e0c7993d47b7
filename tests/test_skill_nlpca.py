"""NLPCA principal curve and the time-aligned mean."""

import numpy as np
import pytest
from wary.controller.base.errors import ArrayCheckError
from wary.controller.skill.metrics import rms_distance
from wary.controller.skill.nlpca import PrincipalCurve, principal_curve, time_aligned_mean

NOISE = 0.004  # m, per coordinate


def truth(p, dim=2):
    cols = [0.1 * p, 0.03 * np.sin(2 * np.pi * p), 0.02 * np.cos(np.pi * p)]
    return np.column_stack(cols[:dim])


def noisy_demos(seed, warp, dim=2, n_demos=6, n=150):
    """Noisy demonstrations of ``truth``; ``warp`` > 0 makes each one run at its own pace."""
    rng = np.random.default_rng(seed)
    demos = []
    for _ in range(n_demos):
        t = np.linspace(0.0, 2.0 + 0.3 * rng.normal(), n)
        u = t / t[-1]
        a = rng.uniform(-warp, warp)
        p = np.clip(u + a * np.sin(np.pi * u) * 2 / np.pi, 0.0, 1.0)
        demos.append((t, truth(p, dim) + NOISE * rng.normal(size=(n, dim))))
    return demos


GT = truth(np.linspace(0.0, 1.0, 2000))


@pytest.fixture(scope="module")
def clean_timing():
    demos = noisy_demos(1, warp=0.0)
    return demos, principal_curve(demos)


def test_recovers_a_known_curve_below_the_noise_level(clean_timing):
    demos, pc = clean_timing
    err = rms_distance(pc.x, GT, 500)
    assert err < 0.5 * NOISE
    assert err < min(rms_distance(x, GT, 500) for _, x in demos)


def test_curve_fields(clean_timing):
    demos, pc = clean_timing
    assert isinstance(pc, PrincipalCurve)
    assert pc.x.shape == (200, 2)
    np.testing.assert_allclose(pc.phase, np.linspace(0, 1, 200))
    assert pc.duration == pytest.approx(np.mean([t[-1] - t[0] for t, _ in demos]))
    np.testing.assert_allclose(pc.t, pc.phase * pc.duration)
    # it runs in the demonstrated direction, from near the start to near the end
    assert np.linalg.norm(pc.x[0] - GT[0]) < 3 * NOISE
    assert np.linalg.norm(pc.x[-1] - GT[-1]) < 3 * NOISE


def test_beats_the_time_aligned_mean_under_timing_variation():
    demos = noisy_demos(2, warp=0.25)
    pc = principal_curve(demos)
    tam = time_aligned_mean(demos)
    err_pc = rms_distance(pc.x, GT, 500)
    err_tam = rms_distance(tam.x, GT, 500)
    assert err_pc <= err_tam
    assert err_pc < NOISE


def test_three_dimensional_and_seeded():
    demos = noisy_demos(3, warp=0.1, dim=3, n_demos=4)
    a = principal_curve(demos, n_points=50, seed=5)
    b = principal_curve(demos, n_points=50, seed=5)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.x.shape == (50, 3)
    assert rms_distance(a.x, truth(np.linspace(0, 1, 2000), 3), 500) < NOISE


def test_time_aligned_mean_of_identical_demos_is_the_demo():
    t = np.linspace(0.0, 1.0, 101)
    x = truth(t)
    tam = time_aligned_mean([(t, x), (2 * t, x)], n_points=101)
    np.testing.assert_allclose(tam.x, x, atol=1e-12)
    assert tam.duration == pytest.approx(1.5)


def test_input_checks():
    t = np.linspace(0, 1, 10)
    with pytest.raises(ArrayCheckError):
        principal_curve([])
    with pytest.raises(ArrayCheckError):
        principal_curve([(t, np.zeros((10, 2))), (t, np.zeros((10, 3)))])
    with pytest.raises(ArrayCheckError):
        time_aligned_mean([(t[::-1], np.zeros((10, 2)))])


@pytest.mark.parametrize("max_warp", [0.05, 0.3])
def test_two_groups_of_demos_give_one_smooth_curve_between_them(max_warp):
    # LASA's multi-model shapes: the same reach demonstrated along two separate routes.
    # A principal curve must not zig-zag between the routes; here it runs between them.
    rng = np.random.default_rng(4)
    demos = []
    for k in range(6):
        t = np.linspace(0.0, 2.0, 120)
        p = t / 2.0
        side = 1.0 if k % 2 else -1.0
        x = np.column_stack([0.1 * p, side * 0.03 * np.sin(np.pi * p)])
        demos.append((t, x + 0.001 * rng.normal(size=x.shape)))
    pc = principal_curve(demos, max_warp=max_warp)
    steps = np.linalg.norm(np.diff(pc.x, axis=0), axis=1)
    assert steps.max() < 3.0 * np.median(steps)
    assert np.abs(pc.x[:, 1]).max() < 0.01
    np.testing.assert_allclose(pc.x[0], np.mean([x[0] for _, x in demos], axis=0), atol=1e-9)


def test_a_single_demo_gives_its_own_smoothed_curve():
    (t, x), = noisy_demos(5, warp=0.0, n_demos=1)
    pc = principal_curve([(t, x)], n_points=80)
    assert rms_distance(pc.x, GT, 500) < NOISE
    np.testing.assert_allclose(pc.x[0], x[0], atol=1e-9)
