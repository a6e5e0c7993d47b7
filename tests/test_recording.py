"""Recording measured_cp samples into demonstrations (pure part of ``wary record``)."""

from __future__ import annotations

import numpy as np
import pytest
from wary.controller.base.errors import InputError
from wary.controller.formats.demonstrations import load_demo_dir, write_demonstration
from wary.controller.formats.recording import Recording, thin, trim_still
from wary.controller.wire import codec


def line_recording(n=200, still=20):
    rec = Recording()
    t0 = 1000.0
    for i in range(n):
        s = min(max(i - still, 0), n - 2 * still) / (n - 2 * still)
        rec.add_pose(t0 + i * 0.002, np.array([-0.05 + 0.1 * s, 0.0, -0.15]), "PSM1_base")
    return rec


def test_skips_zero_and_repeated_stamps():
    rec = Recording()
    assert rec.add_pose(1.0, np.zeros(3))
    assert not rec.add_pose(0.0, np.zeros(3))
    assert not rec.add_pose(1.0, np.zeros(3))
    assert not rec.add_pose(0.5, np.zeros(3))
    assert rec.add_pose(1.1, np.ones(3))
    assert len(rec) == 2 and rec.skipped == 3


def test_trim_and_thin():
    t = np.arange(10) * 0.1
    x = np.zeros((10, 3))
    x[4:7, 0] = [0.01, 0.02, 0.03]
    x[7:, 0] = 0.03
    tt, _ = trim_still(t, x)
    np.testing.assert_allclose(tt, t[3:7])  # from the last still sample to the first settled one
    t2, _ = thin(np.arange(101) * 0.002, np.zeros((101, 3)), 100.0)
    assert len(t2) == 21 and t2[-1] == pytest.approx(0.2)
    assert np.all(np.diff(t2) >= 0.01 - 1e-9)


def test_3d_demonstration_round_trips_through_files(tmp_path):
    rec = line_recording()
    demo = rec.demonstration(rate=100.0)
    assert demo.frame == "PSM1_base"
    assert demo.t[0] == 0.0 and np.all(np.diff(demo.t) > 0)
    assert demo.x.shape[1] == 3
    assert demo.x[0, 0] == pytest.approx(-0.05) and demo.x[-1, 0] == pytest.approx(0.05)
    write_demonstration(tmp_path, "demo_001", demo.t, demo.x, demo.obstacles, demo.frame)
    (loaded,) = load_demo_dir(tmp_path)
    assert loaded.dim == 3 and loaded.is_nominal and loaded.frame == "PSM1_base"
    np.testing.assert_allclose(loaded.x, demo.x, atol=1e-7)


def test_2d_demonstration_projects_path_and_obstacles(tmp_path):
    rec = line_recording()
    rec.set_detections(
        codec.DetectionArray(
            (
                codec.Detection("cat", [0.0, 0.01, -0.15], [0.01, 0.01, 0.01]),
                codec.Detection("pen", [0.02, 0.0, -0.15]),
            ),
            1.0,
            "PSM1_base",
        )
    )
    origin = np.array([-0.05, -0.05, -0.15])
    demo = rec.demonstration(dims=2, plane_origin=origin)
    assert demo.x.shape[1] == 2 and demo.frame is None
    np.testing.assert_allclose(demo.x[0], [0.0, 0.05], atol=1e-12)
    cat, pen = demo.obstacles
    assert cat.class_name == "cat" and cat.position == pytest.approx((0.05, 0.06))
    assert cat.size == pytest.approx((0.01, 0.01, 0.01)) and pen.size is None
    write_demonstration(tmp_path, "d", demo.t, demo.x, demo.obstacles, demo.frame)
    (loaded,) = load_demo_dir(tmp_path)
    assert loaded.dim == 2 and loaded.classes == {"cat", "pen"}


def test_obstacle_changes_are_counted():
    rec = Recording()
    a = codec.DetectionArray((codec.Detection("cat", [0.0, 0.0, 0.0]),))
    b = codec.DetectionArray((codec.Detection("cat", [0.01, 0.0, 0.0]),))
    rec.set_detections(a)
    rec.set_detections(a)
    rec.set_detections(b)
    assert rec.obstacle_changes == 1


def test_errors_name_the_option():
    with pytest.raises(InputError, match="measured_cp"):
        Recording().demonstration()
    rec = Recording()
    for i in range(10):
        rec.add_pose(1.0 + i, np.zeros(3))
    with pytest.raises(InputError, match="did not move"):
        rec.demonstration()
    assert len(rec.demonstration(trim=False).t) == 10
    with pytest.raises(InputError, match="--plane-origin"):
        rec.demonstration(dims=2, trim=False)
