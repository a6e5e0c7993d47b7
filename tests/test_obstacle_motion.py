"""Demonstrations carrying each obstacle's recorded motion, and the IOC's closed loop replaying it."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d
from wary.controller.base.errors import InputError
from wary.controller.formats.demonstrations import (
    Demonstration,
    ObstacleMotion,
    load_demonstration,
    write_demonstration,
)
from wary.controller.formats.scene import ObstacleSpec
from wary.controller.ioc.fit import fit
from wary.controller.ioc.loss import DemoProblem, loss, residuals, simulate
from wary.controller.ioc.params import ParamLayout
from wary.controller.learning.pipeline import demo_problem, with_standoffs
from wary.controller.model.types import ClassParams, ControllerSettings
from wary.controller.problem.limits import Limits
from wary.controller.problem.path_frame import path_frames

SETTINGS = ControllerSettings(30, 0.02, 10, 1e-6, Limits.uniform(2, 5.0, 0.3, [-0.1, -0.1], [0.3, 0.3]), 10.0, 1e-3)
Q = np.full(2, 1e4)
LAYOUT = ParamLayout(2, ("crumb",))
SIGNS = {"crumb": -1.0}
TRUE = ClassParams(-20.0, np.diag([0.02**2, 0.02**2]))


def _spec(cls, pos, **kw):
    return ObstacleSpec.model_validate({"class": cls, "position": list(pos), **kw})


def test_motion_round_trip_and_old_files_stay_valid(tmp_path):
    t = np.linspace(0, 1, 11)
    x = np.column_stack([t * 0.1, t * 0.0])
    m = ObstacleMotion(np.array([0.2, 0.5, 0.9]), np.array([[0.05, 0.0], [0.07, 0.001], [0.09, 0.002]]))
    write_demonstration(tmp_path, "moved", t, x, [_spec("crumb", [0.05, 0.0]), _spec("vase", [0.1, 0.03])],
                        motions=[m, None])
    d = load_demonstration(tmp_path / "moved.yaml")
    assert d.motion(1) is None and d.motion(0) is not None
    np.testing.assert_allclose(d.motion(0).t, m.t, atol=1e-6)
    np.testing.assert_allclose(d.motion(0).x, m.x, atol=1e-7)
    assert (tmp_path / "moved_motion_0.csv").is_file() and not (tmp_path / "moved_motion_1.csv").exists()
    # a demonstration without motion (every file written before) loads as before
    write_demonstration(tmp_path, "still", t, x, [_spec("crumb", [0.05, 0.0])])
    s = load_demonstration(tmp_path / "still.yaml")
    assert s.motions == () and s.motion(0) is None
    assert "motion" not in (tmp_path / "still.yaml").read_text()


def test_zero_order_hold():
    m = ObstacleMotion(np.array([0.2, 0.5]), np.array([[1.0, 0.0], [2.0, 0.0]]))
    got = m.at(np.array([0.0, 0.19, 0.2, 0.3, 0.5, 9.0]), np.array([0.5, 0.0]))
    np.testing.assert_allclose(got[:, 0], [0.5, 0.5, 1.0, 1.0, 2.0, 2.0])


@pytest.mark.parametrize("csv_text, field, words", [
    (None, "obstacles[0].motion", "not found"),
    ("t,x,y,z\n0,0,0,0\n1,0,0,0\n", "line 1", "expected 2 coordinates"),
    ("t,x,y\n0,0,0\n0,1,0\n", None, "increas"),
])
def test_bad_motion_names_the_file_and_field(tmp_path, csv_text, field, words):
    (tmp_path / "d.csv").write_text("t,x,y\n0,0,0\n1,0.1,0\n")
    (tmp_path / "d.yaml").write_text(
        "trajectory: d.csv\nobstacles:\n- class: crumb\n  position: [0.05, 0]\n  motion: d_motion.csv\n")
    if csv_text is not None:
        (tmp_path / "d_motion.csv").write_text(csv_text)
    with pytest.raises(InputError) as e:
        load_demonstration(tmp_path / "d.yaml")
    assert words in str(e.value)
    if field:
        assert field in str(e.value)


def _line(T=3.0, dt=0.02):
    K = round(T / dt)
    s = np.arange(K + 1) * dt / T
    sm = 10 * s**3 - 15 * s**4 + 6 * s**5
    dsm = (30 * s**2 - 60 * s**3 + 30 * s**4) / T
    goal = np.array([0.15, 0.0])
    return np.outer(sm, goal), np.outer(dsm, goal)


def _problem(name, rp, rv, track, target=None):
    frames = path_frames(rp, track[0])
    tf = np.stack([path_frames(rp, p) for p in track])
    return DemoProblem(name, np.zeros(4), rp, rv, np.zeros_like(rp) if target is None else target, ("crumb",),
                       track[0], frames, track, tf)


def _pushed_track(rp, start, lead=0.012):
    """A crumb that rests at ``start`` until the tool's nominal comes within ``lead`` of it, then rides ahead."""
    out = np.empty((len(rp), 1, 2))
    pos = np.array(start, float)
    for k, p in enumerate(rp):
        if p[0] + lead > pos[0] and p[0] < pos[0] + 0.01:
            pos = np.array([p[0] + lead, pos[1]])
        out[k, 0] = pos
    return out


def test_a_held_track_is_the_static_loop_and_steps_see_only_their_entry():
    rp, rv = _line()
    n = len(rp) - 1
    theta = LAYOUT.pack({"crumb": TRUE})
    still = np.broadcast_to([[0.06, 0.01]], (n + 1, 1, 2)).copy()
    a = simulate(_problem("a", rp, rv, still), SETTINGS, LAYOUT, theta, Q, signs=SIGNS)
    b = simulate(DemoProblem("b", np.zeros(4), rp, rv, np.zeros_like(rp), ("crumb",), still[0],
                             path_frames(rp, still[0])), SETTINGS, LAYOUT, theta, Q, signs=SIGNS)
    np.testing.assert_allclose(a.X, b.X, atol=1e-12)
    # the object appears near the path only at step 60: before it the loop is that of the far object
    far = np.broadcast_to([[0.06, 0.2]], (n + 1, 1, 2)).copy()
    jump = far.copy()
    jump[60:] = [[0.06, 0.01]]
    c = simulate(_problem("c", rp, rv, far), SETTINGS, LAYOUT, theta, Q, signs=SIGNS)
    d = simulate(_problem("d", rp, rv, jump), SETTINGS, LAYOUT, theta, Q, signs=SIGNS)
    np.testing.assert_allclose(d.X[:61], c.X[:61], atol=1e-12)
    assert np.max(np.abs(d.X[62:] - c.X[62:])) > 1e-4


def _demos(rng, count, noise, motion=True):
    out = []
    for i in range(count):
        rp, rv = _line(3.0 + rng.uniform(-0.2, 0.2))
        start = [rng.uniform(0.04, 0.08), rng.choice([-1, 1]) * rng.uniform(0.006, 0.016)]
        track = _pushed_track(rp, start)
        prob = _problem(f"d{i}", rp, rv, track)
        clean = simulate(prob, SETTINGS, LAYOUT, LAYOUT.pack({"crumb": TRUE}), Q, signs=SIGNS).p
        jitter = gaussian_filter1d(rng.normal(size=clean.shape), 5, axis=0)
        noisy = clean + jitter / jitter.std() * noise
        out.append(_problem(prob.name, rp, rv, track if motion else track[:1].repeat(len(rp), 0), noisy))
    return out


def test_residual_jacobian_with_moving_obstacles_matches_finite_differences():
    probs = _demos(np.random.default_rng(3), 2, 0.0)
    theta = LAYOUT.pack({"crumb": ClassParams(-15.0, np.array([[0.022**2, 1e-5], [1e-5, 0.018**2]]))})
    _, J = residuals(probs, SETTINGS, LAYOUT, theta, Q, signs=SIGNS, jacobian=True)
    eps = 1e-6
    for j in range(LAYOUT.size):
        e = np.zeros(LAYOUT.size)
        e[j] = eps
        fd = (residuals(probs, SETTINGS, LAYOUT, theta + e, Q, signs=SIGNS)
              - residuals(probs, SETTINGS, LAYOUT, theta - e, Q, signs=SIGNS)) / (2 * eps)
        assert np.linalg.norm(J[:, j] - fd) <= 0.05 * np.linalg.norm(fd) + 1e-9


@pytest.mark.slow  # 27 s: make test-all; in make test the crumb class is learned from the shipped sweep
# demonstrations, their recorded motions replayed, by tests/integration/test_sweep_integration.py
def test_learning_a_pushed_object_needs_its_recorded_motion():
    """Demonstrations made by the controller with a known attracting class and a crumb that moves: the fit that
    replays the motion learns an attracting class that explains held-out demonstrations near their noise; the fit that
    believes the crumb stood still explains them worse."""
    rng = np.random.default_rng(0)
    train, test = _demos(rng, 5, 0.0005), _demos(rng, 3, 0.0005)
    grid = dict(grid_weights=np.geomspace(3.0, 100.0, 3), grid_widths=np.geomspace(0.01, 0.04, 3))  # test time
    res = fit(train, SETTINGS, LAYOUT, Q, restarts=1, signs=SIGNS, **grid)
    learned = LAYOUT.unpack(res.theta, SIGNS)["crumb"]
    assert learned.weight < 0
    noise = np.sqrt(loss(test, SETTINGS, LAYOUT, LAYOUT.pack({"crumb": TRUE}), Q, signs=SIGNS))
    held_out = np.sqrt(loss(test, SETTINGS, LAYOUT, res.theta, Q, signs=SIGNS))
    assert held_out <= 1.3 * noise
    still = [DemoProblem(p.name, p.s0, p.ref_p, p.ref_v, p.target, p.classes, p.positions, p.frames) for p in train]
    blind = fit(still, SETTINGS, LAYOUT, Q, restarts=1, signs=SIGNS, **grid)
    assert np.sqrt(loss(test, SETTINGS, LAYOUT, blind.theta, Q, signs=SIGNS)) > 3 * held_out


class _Skill:
    def rollout(self, start, goal, duration, dt):
        from types import SimpleNamespace

        rp, rv = _line(duration, dt)
        return SimpleNamespace(x=start + rp / 0.15 * (goal - start)[0], v=rv / 0.15 * (goal - start)[0])


def test_demo_problem_samples_the_motion_at_each_step_with_the_standoff():
    t = np.arange(0, 3.0001, 0.01) + 5.0  # the demonstration's clock need not start at 0
    x = np.column_stack([np.linspace(0, 0.15, len(t)), np.zeros(len(t))])
    m = ObstacleMotion(np.array([6.0, 7.0]), np.array([[0.08, 0.005], [0.1, 0.005]]))
    demo = Demonstration("d", t, x, (_spec("crumb", [0.06, 0.005]),), motions=(m,))
    p = with_standoffs(demo_problem(demo, _Skill(), SETTINGS), {"crumb": 0.01})
    assert p.tracks.shape == (p.n_steps + 1, 1, 2) and p.track_frames.shape == (p.n_steps + 1, 1, 2, 2)
    # before t = 6 s the crumb rests where it started; from 7 s at its last sample; 1 cm behind along +x
    np.testing.assert_allclose(p.tracks[0, 0], [0.05, 0.005], atol=1e-9)
    np.testing.assert_allclose(p.tracks[49, 0], [0.05, 0.005], atol=1e-9)
    np.testing.assert_allclose(p.tracks[50, 0], [0.07, 0.005], atol=1e-9)
    np.testing.assert_allclose(p.tracks[-1, 0], [0.09, 0.005], atol=1e-9)
    np.testing.assert_allclose(p.positions[0], [0.05, 0.005], atol=1e-9)


def test_a_replayed_sweep_in_the_simulator_records_the_crumb_it_pushes():
    """The generator's recorder (real PyBullet, the sweep's brush and crumb): a crumb in the brush's way is pushed
    along, sampled at 10 Hz from where it was placed; one beside the stroke stays put."""
    from wary.controller.formats.scene import load_scene
    from wary.controller.tasks.sweep.sim.replay import record_object_motion

    from tests.support.paths import ROOT

    scene = load_scene(ROOT / "examples" / "sweep" / "scene.yaml")
    t = np.linspace(0.0, 1.0, 101)
    s = t * t * (3 - 2 * t)
    x = np.column_stack([0.05 * s, np.zeros_like(s)])
    ahead, beside = record_object_motion(scene, [("crumb", [0.03, 0.0]), ("crumb", [0.03, 0.04])], t, x, after=0.2)
    assert ahead.shape[1] == 3 and np.allclose(np.diff(ahead[:, 0]), 0.1, atol=0.003)
    np.testing.assert_allclose(ahead[0, 1:], [0.03, 0.0], atol=0.002)
    assert ahead[-1, 1] > 0.05  # pushed ahead of the brush's face, past where the tip stopped
    assert np.max(np.abs(beside[:, 1:] - [0.03, 0.04])) < 0.002
