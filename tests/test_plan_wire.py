"""The plan and the nominal on the wire: nav_msgs/Path bytes, and what the controller puts in them and when."""

from __future__ import annotations

import numpy as np
import pytest
from wary.controller.formats.scene import load_scene
from wary.controller.service.plan_wire import PlanOutbox
from wary.controller.service.states import HOLDING, STOPPED
from wary.controller.wire import codec
from wary.controller.wire.errors import DecodeError

from tests.support.control_loop import Loop, scene_detections
from tests.support.paths import SCENES


def rosbags_path_bytes(m: codec.TimedPath) -> bytes:
    """The same message serialised by rosbags' own CDR writer."""
    store = codec.typestore()
    T = store.types

    def header(t, frame):
        sec, nsec = codec.seconds_to_stamp(t)
        return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec), frame_id=frame)

    poses = [T["geometry_msgs/msg/PoseStamped"](header=header(t, m.frame_id), pose=codec._pose(p, q))
             for p, q, t in zip(m.positions, m.orientations, m.stamps, strict=True)]
    ros = T[codec.NAV_PATH](header=header(m.stamp, m.frame_id), poses=poses)
    return bytes(store.serialize_cdr(ros, codec.NAV_PATH, little_endian=True))


@pytest.mark.parametrize("n", [0, 1, 2, 3, 31])
@pytest.mark.parametrize("frame", ["", "a", "ab", "abc", "abcd", "PSM1_base", "PSM12_base", "é_base"])
def test_path_encoder_writes_what_rosbags_writes_and_decodes_back(n, frame):
    rng = np.random.default_rng(n + 7 * len(frame))
    m = codec.TimedPath(rng.normal(size=(n, 3)), 1.7e9 + rng.uniform(0, 10, n), rng.normal(size=(n, 4)),
                        1.7e9 + 0.123456789, frame)
    data = codec.encode_path(m)
    assert data == rosbags_path_bytes(m)
    back = codec.decode_path(data)
    assert back.frame_id == frame and back.stamp == pytest.approx(m.stamp, abs=1e-9)
    assert np.array_equal(back.positions, m.positions) and np.array_equal(back.orientations, m.orientations)
    assert np.allclose(back.stamps, m.stamps, rtol=0, atol=1e-6)


def test_path_decoder_refuses_non_finite_poses_and_bad_stamps():
    good = codec.TimedPath(np.zeros((2, 3)), [1.0, 2.0], None, 1.0, "PSM1_base")
    bad = codec.encode_path(codec.TimedPath(np.array([[0, 0, 0], [np.nan, 0, 0]]), [1.0, 2.0], None, 1.0, "f"))
    with pytest.raises(DecodeError, match="nav_msgs/msg/Path"):
        codec.decode_path(bad)
    data = bytearray(codec.encode_path(good))
    data[8:12] = (10**9).to_bytes(4, "little")  # the header's nanosec
    with pytest.raises(DecodeError, match="nanosec"):
        codec.decode_path(bytes(data))
    with pytest.raises(DecodeError):
        codec.decode_path(codec.encode_path(good)[:-9])
    with pytest.raises(ValueError, match="stamps"):
        codec.TimedPath(np.zeros((2, 3)), [1.0])


def test_the_plan_goes_out_at_20_hz_while_moving_with_h_plus_1_points_from_the_setpoint(planar_model_dir):
    scene = load_scene(SCENES / "cat_chair.yaml")
    loop = Loop(planar_model_dir, scene.start, horizon=25)
    loop.set_detections(scene_detections(scene, loop.frame))
    out = PlanOutbox("PSM1_base", 20.0)
    plans, nominals, commands = [], [], []
    goals = (scene.goal, np.array(scene.goal) - [0.02, 0.0])  # the second goal: a short motion, its own nominal
    for goal in goals:
        loop.send_goal(goal)
        for _ in range(round(12.0 / 0.002)):
            cmd = loop.step()
            now = loop.t + 4e-4  # the time the loop ticked the controller (Loop.step)
            if cmd is not None:
                stamp = 1.7e9 + now  # a wall clock
                commands.append((stamp, cmd.position))
                nominal = out.nominal(loop.ctl, stamp)
                if nominal is not None:
                    nominals.append(codec.decode_path(codec.encode_path(nominal)))
                plan = out.plan(loop.ctl, now, stamp, cmd.position)
                if plan is not None:
                    plans.append(codec.decode_path(codec.encode_path(plan)))
            if loop.ctl.state in (HOLDING, STOPPED):
                break
        assert loop.ctl.state == HOLDING, loop.ctl.reason
        assert out.plan(loop.ctl, loop.t + 1.0, 0.0, np.zeros(3)) is None  # nothing while holding
    assert len(nominals) == len(goals)  # once per goal
    for nom, goal in zip(nominals, goals, strict=True):
        assert nom.frame_id == "PSM1_base"
        assert np.allclose(nom.positions[-1], loop.frame.to_base(np.array(goal)), atol=1e-6)
        assert np.allclose(np.diff(nom.stamps), loop.ctl.dt, atol=1e-6)
    sent = dict(commands)
    vmax = float(np.max(loop.model.settings.limits.vel))
    streaming = commands[-1][0] - commands[0][0]
    assert len(plans) == pytest.approx(20.0 * streaming, rel=0.1)
    for p in plans:
        assert p.frame_id == "PSM1_base" and p.positions.shape == (25 + 1, 3)
        assert np.allclose(np.diff(p.stamps), loop.ctl.dt, atol=1e-6) and p.stamps[0] == pytest.approx(p.stamp)
        setpoint = sent[p.stamp]  # the servo_cp of the same tick
        assert np.linalg.norm(p.positions[0] - setpoint) < 1e-3
        # the solved horizon follows on from it: one model step at most at the velocity limit, and in the plane
        assert np.linalg.norm(p.positions[1] - setpoint) <= vmax * loop.ctl.dt + 1e-3
        assert np.allclose(p.positions[:, 2], setpoint[2])
    gaps = np.diff([p.stamp for p in plans])
    assert np.median(gaps) == pytest.approx(0.05, abs=0.0021)


def test_plan_rate_zero_publishes_nothing(planar_model_dir):
    scene = load_scene(SCENES / "cat_chair.yaml")
    loop = Loop(planar_model_dir, scene.start)
    loop.send_goal(scene.goal)
    out = PlanOutbox("PSM1_base", 0.0)
    for _ in range(200):
        loop.step()
        assert out.nominal(loop.ctl, 1.0) is None and out.plan(loop.ctl, loop.t, 1.0, np.zeros(3)) is None
    assert loop.ctl.stream is not None
