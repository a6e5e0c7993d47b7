"""The shipped 3-D example (examples/spatial): a model learned in PSM1_base against a tuned steering-angle DMP.

Held-out 3-D scenes (a cat, the example's own vase, both, a new goal with a cat) are planned with
``wary plan``'s closed loop and compared with the demonstrator's answer to each, as the planar
examples are (tests/test_examples.py): the RMS distance after arc-length resampling against Hoffmann's
steering-angle coupling on the same DMP, (gamma, beta) grid-tuned per class on the same training
demonstrations; the clearance kept from each obstacle against the demonstrated one.

Two references: the held-out demonstration (one noisy trial of the demonstrator: tremor, endpoint and
6 % clearance jitter) and the demonstrator's intended answer, the noise-free path of
``wary.sim.demonstrator.Demonstrator.path`` for the same scene (what a person means to do; the
held-out trial lies 1.1-1.8 mm from it). Measured on the development machine against the trial:
0.20x (cat), 0.38x (vase), 0.24x (cat + vase), 0.20x (new goal) of the baseline's, 0.24x over the
four scenes together; against the intended answer 0.16x, 0.21x, 0.17x, 0.19x. The vase's figure
against the trial is the noise floor's: its response is a small swerve (about 2 cm) that the
baseline follows within 5-6 mm, and our plan is 1.0 mm from the intended path but 2.2 mm from a
trial that itself lies 1.5 mm from it.
"""

from __future__ import annotations

import numpy as np
import pytest
from wary.controller.formats.demonstrations import load_demo_dir, load_demonstration
from wary.controller.formats.scene import load_scene
from wary.controller.model.files import read_model
from wary.controller.planning.plan import catalogue_for, plan
from wary.controller.skill import grid_tune, rms_distance, rollout_steering
from wary.sim.demonstrator import Demonstrator, spatial_board, spatial_responses

from tests.support.paths import SPATIAL

HELDOUT = sorted(p.stem for p in (SPATIAL / "heldout" / "scenes").glob("*.yaml"))


@pytest.fixture(scope="module")
def results(spatial_model_dir):
    """Per held-out scene: (our RMS, the baseline's RMS, planned clearances, demonstrated clearances, goal error,
    our RMS and the baseline's against the demonstrator's intended path)."""
    model = read_model(spatial_model_dir)
    demos = [d for d in load_demo_dir(SPATIAL / "demos") if not d.is_nominal]
    data = [(d.t - d.t[0], d.x, np.array([o.position for o in d.obstacles])) for d in demos]
    tuned = grid_tune(model.skill, data, [[o.class_name for o in d.obstacles] for d in demos])
    catalogue = catalogue_for(spatial_model_dir)
    person = Demonstrator(spatial_board(), spatial_responses())  # path() draws no noise: the seed is unused
    out = {}
    for name in HELDOUT:
        scene = load_scene(SPATIAL / "heldout" / "scenes" / f"{name}.yaml")
        demo = load_demonstration(SPATIAL / "heldout" / "demos" / f"{name}.yaml")
        result = plan(model, scene, catalogue)
        obstacles = np.array([o.position for o in scene.obstacles])
        baseline = rollout_steering(model.skill, np.array(scene.start), np.array(scene.goal), scene.duration, 0.01,
                                    obstacles, [tuned[o.class_name].gamma for o in scene.obstacles],
                                    [tuned[o.class_name].beta for o in scene.obstacles])
        demonstrated = np.array([np.min(np.linalg.norm(demo.x - o, axis=1)) for o in obstacles])
        moved = np.linalg.norm(np.array(scene.goal) - person.board.goal) > 1e-9
        intended = person.path([(o.class_name, np.array(o.position)) for o in scene.obstacles],
                               np.array(scene.goal) if moved else None)
        out[name] = (rms_distance(result.trajectory.p, demo.x), rms_distance(baseline.x, demo.x), result.clearances,
                     demonstrated, float(np.linalg.norm(result.trajectory.p[-1] - np.array(scene.goal))),
                     rms_distance(result.trajectory.p, intended), rms_distance(baseline.x, intended))
    return out


@pytest.mark.slow  # the 3-D example learned: 44-60 s, with tests/test_service_spatial.py and
# tests/integration/test_spatial_run.py (the only tests of make test that used it): make test-all
def test_a_3d_model_is_learned_with_the_examples_own_class(spatial_model_dir):
    model = read_model(spatial_model_dir)
    assert model.dim == 3 and model.frame == "PSM1_base" and set(model.classes) == {"cat", "vase"}
    for p in model.classes.values():
        assert p.covariance.shape == (3, 3) and np.linalg.eigvalsh(p.covariance).min() > 0 and p.weight > 0
    vase = catalogue_for(spatial_model_dir)["vase"]
    assert vase.spec.geometry.type == "cylinder" and vase.spec.safety_margin == 0.002  # the example's, carried
    assert model.default_class == "cat"


def test_heldout_scenes_cover_the_cases():
    assert HELDOUT == ["cat", "cat_vase", "new_goal", "vase"]


@pytest.mark.slow  # with the next: 48-53 s planning the held-out 3-D scenes and the baseline: make test-all; in
# make test the 3-D model learned (above), the held-out cat scene through the processes
# (tests/integration/test_spatial_run.py) and 3-D avoidance in the control step (tests/test_service_spatial.py)
@pytest.mark.parametrize("name", HELDOUT)
def test_heldout_3d_scene(results, name):
    ours, theirs, planned, demonstrated, goal_error, ours_intended, theirs_intended = results[name]
    # README "In 3-D": ratios 0.20-0.38 per scene, clearances within 4.4 %; bounds just outside them
    assert ours <= 0.40 * theirs, (ours, theirs)  # the vase's 0.38 is the trial's noise (module docstring)
    assert ours_intended <= 0.25 * theirs_intended, (ours_intended, theirs_intended)  # 0.16-0.21
    assert np.all(np.abs(planned - demonstrated) <= 0.08 * demonstrated), (planned, demonstrated)
    assert goal_error <= 0.002
    print(f"{name}: ratio {ours / theirs:.3f} (intended {ours_intended / theirs_intended:.3f}), "
          f"clearances {np.round(1000 * planned, 1)} / "
          f"{np.round(1000 * demonstrated, 1)} mm, goal error {1000 * goal_error:.3f} mm")


@pytest.mark.slow
def test_heldout_3d_scenes_together_beat_the_steering_baseline_threefold(results):
    ours = sum(r[0] for r in results.values())
    theirs = sum(r[1] for r in results.values())
    assert ours <= 0.30 * theirs, {k: round(v[0] / v[1], 3) for k, v in results.items()}  # README: 0.24
