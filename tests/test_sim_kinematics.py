"""PSM kinematics: the DH model, the closed-form IK, and the URDF in PyBullet against both."""

from __future__ import annotations

import numpy as np
import pytest
from wary.sim import kinematics as kin
from wary.sim.psm_urdf import psm_urdf, rotation_to_rpy
from wary.sim.world import World, urdf_path


def random_joints(rng, n, *, cartesian=False):
    q = rng.uniform(kin.JOINT_LOWER, kin.JOINT_UPPER, size=(n, 6))
    if cartesian:
        q[:, 2] = rng.uniform(kin.INSERTION_MIN_CARTESIAN, kin.JOINT_UPPER[2], size=n)
    return q


@pytest.fixture(scope="module")
def world():
    w = World()
    try:
        yield w
    finally:
        w.close()


def test_zero_pose_and_home():
    # at q = 0 the shaft points along -z of PSM1_base; the straight tool's tip is q3 - 0.0065 m out
    np.testing.assert_allclose(kin.shaft_direction(np.zeros(6)), [0, 0, -1], atol=1e-15)
    np.testing.assert_allclose(
        kin.tip_position(kin.HOME_JOINTS), [0, 0, -(0.12 - 0.0065)], atol=1e-12
    )
    assert kin.INSERTION_MIN_CARTESIAN == pytest.approx(0.0606)
    assert kin.shaft_depth(np.array([0, 0, kin.INSERTION_MIN_CARTESIAN, 0, 0, 0])) == pytest.approx(
        0.045
    )


def test_dh_chain_matches_closed_forms():
    rng = np.random.default_rng(0)
    for q in random_joints(rng, 200):
        frames = kin.forward_frames(q)
        np.testing.assert_allclose(frames[2, :3, :3], kin.shaft_rotation(q[0], q[1]), atol=1e-12)
        # the RCM (origin) is on the shaft axis for every configuration
        o3, z3 = frames[2, :3, 3], frames[2, :3, 2]
        assert np.linalg.norm(np.cross(o3, z3)) < 1e-12
        np.testing.assert_allclose(frames[3, :3, 3], (q[2] - kin.SHAFT_END_BEHIND) * z3, atol=1e-12)
        assert np.linalg.norm(frames[5, :3, 3] - frames[4, :3, 3]) == pytest.approx(
            kin.WRIST_LENGTH
        )


def test_fast_forward_kinematics_equals_the_dh_chain():
    rng = np.random.default_rng(5)
    for q in random_joints(rng, 300):
        np.testing.assert_allclose(kin.forward_kinematics(q), kin.forward_frames(q)[6], atol=1e-12)


def test_the_quaternion_is_scipys_in_every_branch():
    from scipy.spatial.transform import Rotation

    rots = Rotation.random(400, random_state=3).as_matrix()
    rots = np.concatenate([rots, [np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1])]])
    branches = set()
    for r in rots:
        rows = tuple(tuple(row) for row in r)
        want = Rotation.from_matrix(r).as_quat()
        want = -want if want[3] < 0 else want  # the same quaternion with w >= 0
        np.testing.assert_allclose(kin.rotation_rows_to_quaternion(rows), want, atol=1e-15)
        np.testing.assert_allclose(kin.rotation_to_quaternion(r), want, atol=1e-15)
        tr = np.trace(r)
        branches.add(0 if tr > 0 else 1 if r[0, 0] > max(r[1, 1], r[2, 2]) else 2 if r[1, 1] > r[2, 2] else 3)
    assert branches == {0, 1, 2, 3}
    q = random_joints(np.random.default_rng(6), 1)[0]
    pos, rot = kin.tip_pose_rows(q)
    np.testing.assert_allclose(pos, kin.forward_frames(q)[6][:3, 3], atol=1e-12)
    np.testing.assert_allclose(rot, kin.forward_frames(q)[6][:3, :3], atol=1e-12)


def test_dh_transform_matches_composition():
    def rx(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])

    def rz(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])

    def tr(x, z):
        t = np.eye(4)
        t[0, 3], t[2, 3] = x, z
        return t

    for alpha, a, theta, d in [(0.3, 0.1, -0.7, 0.2), (-1.5, 0.0, 2.0, -0.4)]:
        expected = rx(alpha) @ tr(a, 0) @ rz(theta) @ tr(0, d)
        np.testing.assert_allclose(kin.dh_transform(alpha, a, theta, d), expected, atol=1e-15)


def test_ik_round_trip():
    rng = np.random.default_rng(1)
    for q in random_joints(rng, 500, cartesian=True):
        p = kin.tip_position(q)
        sol = kin.inverse_kinematics(p, q[3:])
        assert sol.exact
        np.testing.assert_allclose(kin.tip_position(sol.q), p, atol=1e-9)
        np.testing.assert_array_equal(sol.q[3:], q[3:])
        assert np.all(sol.q >= kin.JOINT_LOWER) and np.all(sol.q <= kin.JOINT_UPPER)


def test_ik_keeps_the_shaft_end_past_45_mm_and_clamps():
    # a target 2 cm below the RCM is too shallow: the shaft end is kept 45 mm out, same direction
    sol = kin.inverse_kinematics([0.0, 0.0, -0.02])
    assert not sol.exact
    assert kin.shaft_depth(sol.q) == pytest.approx(kin.MIN_SHAFT_DEPTH)
    np.testing.assert_allclose(kin.shaft_direction(sol.q), [0, 0, -1], atol=1e-12)
    # too deep: insertion at its upper limit
    sol = kin.inverse_kinematics([0.0, 0.0, -0.5])
    assert not sol.exact and sol.q[2] == pytest.approx(kin.JOINT_UPPER[2])
    # beyond the pitch limit: clamped, still inside every limit
    sol = kin.inverse_kinematics([0.0, 0.15, -0.02])
    assert not sol.exact
    assert np.all(sol.q >= kin.JOINT_LOWER) and np.all(sol.q <= kin.JOINT_UPPER)
    with pytest.raises(ValueError):
        kin.inverse_kinematics([np.nan, 0, -0.1])


def test_quaternions():
    rng = np.random.default_rng(2)
    for q in random_joints(rng, 50):
        r = kin.forward_kinematics(q)[:3, :3]
        quat = kin.rotation_to_quaternion(r)
        assert quat[3] >= 0
        np.testing.assert_allclose(kin.quaternion_to_rotation(quat), r, atol=1e-12)


def test_rpy_handles_gimbal_lock():
    for r in (np.array([[0, -1, 0], [0, 0, -1], [1, 0, 0.0]]), kin.TOOLTIP_ROTATION):
        roll, pitch, yaw = rotation_to_rpy(r)
        cr, sr, cp, sp, cy, sy = (
            np.cos(roll),
            np.sin(roll),
            np.cos(pitch),
            np.sin(pitch),
            np.cos(yaw),
            np.sin(yaw),
        )
        rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
        ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
        rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
        np.testing.assert_allclose(rz @ ry @ rx, r, atol=1e-12)


def test_shipped_urdf_is_generated_from_the_dh_table():
    with open(urdf_path(), encoding="utf-8") as fh:
        assert fh.read() == psm_urdf(), (
            "regenerate: python -m wary.sim.psm_urdf > sim/urdf/psm.urdf"
        )


def test_pybullet_fk_equals_dh(world):
    rng = np.random.default_rng(3)
    for q in random_joints(rng, 300):
        world.reset_joints(q)
        measured, _ = world.joint_state()
        np.testing.assert_allclose(measured, q, atol=1e-12)
        links = world.link_frames()
        frames = kin.forward_frames(q)
        assert np.abs(links[1:, :3, 3] - frames[:, :3, 3]).max() < 1e-6  # m
        assert (
            np.abs(links[1:, :3, :3] - frames[:, :3, :3]).max() < 1e-5
        )  # PyBullet's float quaternions


def test_rcm_stays_fixed_during_physics_motion(world):
    """Drive random targets through the physics servo: the shaft line keeps passing the RCM."""
    rng = np.random.default_rng(4)
    world.reset_joints(kin.HOME_JOINTS)
    worst = 0.0
    moved = 0.0
    start = world.link_frames()[7, :3, 3]
    for target in random_joints(rng, 8, cartesian=True):
        world.set_joint_targets(target)
        for _ in range(25):
            world.step(4)
            links = world.link_frames()
            o3, o4 = links[3, :3, 3], links[4, :3, 3]  # two points on the shaft axis
            axis = (o4 - o3) / np.linalg.norm(o4 - o3)
            worst = max(worst, float(np.linalg.norm(np.cross(-o3, axis))))
            moved = max(moved, float(np.linalg.norm(links[7, :3, 3] - start)))
    assert moved > 0.05  # the arm really moved
    assert worst < 1e-6
