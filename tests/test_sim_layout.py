"""Scene layout in PSM1_base (plane, table, walls, obstacles) and the world built from it."""

from __future__ import annotations

import numpy as np
import pytest
from wary.controller.base.errors import InputError
from wary.controller.formats.plane import DEFAULT_PLANE_ORIGIN, plane_origin_of, to_base, to_plane
from wary.controller.formats.scene import ObstacleSpec, Scene
from wary.sim import kinematics as kin
from wary.sim.layout import (
    TABLE_BELOW_PLANE,
    WALL_HEIGHT,
    Box,
    Sphere,
    default_obstacle_geometry,
    layout_scene,
)
from wary.sim.world import World

SCENE_2D = Scene.model_validate(
    {
        "start": [0.0, 0.05],
        "goal": [0.1, 0.05],
        "obstacles": [
            {"class": "cat", "position": [0.05, 0.06]},
            {"class": "chair", "position": [0.07, 0.03], "size": [0.02, 0.02, 0.04]},
        ],
        "walls": [[[0.0, 0.0], [0.1, 0.0]], [[0.0, 0.1], [0.05, 0.12], [0.1, 0.1]]],
    }
)


def test_plane_mapping_round_trip():
    origin = plane_origin_of(None)
    np.testing.assert_array_equal(origin, DEFAULT_PLANE_ORIGIN)
    pts = np.array([[0.0, 0.0], [0.1, -0.02]])
    base = to_base(pts, origin)
    np.testing.assert_allclose(base, [[-0.05, -0.05, -0.15], [0.05, -0.07, -0.15]])
    np.testing.assert_allclose(to_plane(base, origin), pts)
    assert plane_origin_of(SCENE_2D, (0.0, 0.0, -0.1))[2] == -0.1
    with pytest.raises(InputError, match="plane_origin"):
        plane_origin_of(None, (0.0, np.nan, 0.0))


def test_default_plane_square_is_reachable():
    origin = plane_origin_of(None)
    for x in np.linspace(-0.05, 0.15, 9):
        for y in np.linspace(-0.05, 0.15, 9):
            p = to_base(np.array([[x, y]]), origin)[0]
            sol = kin.inverse_kinematics(p)
            assert sol.exact, (x, y)


def test_layout_of_a_planar_scene():
    lay = layout_scene(SCENE_2D)
    origin = np.array(DEFAULT_PLANE_ORIGIN)
    assert lay.dim == 2
    np.testing.assert_allclose(lay.start, origin + np.array([0.0, 0.05, 0.0]))
    table_top = lay.table.center[2] + lay.table.extents[2] / 2
    assert table_top == pytest.approx(origin[2] - TABLE_BELOW_PLANE)
    assert len(lay.walls) == 3  # one segment, then two
    first = lay.walls[0]
    np.testing.assert_allclose(first.center[:2], origin[:2] + np.array([0.05, 0.0]))
    assert first.extents[0] == pytest.approx(0.1) and first.yaw == pytest.approx(0.0)
    assert first.center[2] - first.extents[2] / 2 == pytest.approx(table_top)
    assert first.extents[2] == WALL_HEIGHT
    assert lay.walls[1].yaw == pytest.approx(np.arctan2(0.02, 0.05))
    cat, chair = lay.obstacles
    np.testing.assert_allclose(cat.position, origin + np.array([0.05, 0.06, 0.0]))
    assert isinstance(cat.geometry, Sphere) and cat.geometry.radius == pytest.approx(0.005)
    assert chair.geometry.radius == pytest.approx(0.02)
    np.testing.assert_allclose(chair.size, [0.04, 0.04, 0.04])


def test_geometry_hook():
    def boxes(ob: ObstacleSpec):
        return Box((0.01, 0.02, 0.03))

    lay = layout_scene(SCENE_2D, geometry_for=boxes)
    np.testing.assert_allclose(lay.obstacles[0].size, [0.01, 0.02, 0.03])
    assert default_obstacle_geometry(
        ObstacleSpec(**{"class": "x", "position": (0.0, 0.0)})
    ) == Sphere(0.005)


def test_world_builds_scene_bodies():
    lay = layout_scene(SCENE_2D)
    with World(lay) as world:
        assert len(world.wall_bodies) == 3 and len(world.obstacle_bodies) == 2
        import pybullet as p

        pos, _ = p.getBasePositionAndOrientation(
            world.obstacle_bodies[0], physicsClientId=world.cid
        )
        np.testing.assert_allclose(pos, lay.obstacles[0].position, atol=1e-9)
        # the tool tip at home is clear of the table
        tip = world.link_frames()[7, :3, 3]
        assert tip[2] > lay.table.center[2] + lay.table.extents[2] / 2


def test_keyboard_teleop_mapping():
    from wary.sim.teleop import KeyCodes, read_keys

    codes = KeyCodes.from_pybullet()
    commands, direction = read_keys({ord("h"): codes.was_triggered | codes.is_down}, codes)
    assert commands == ["home"] and direction is None
    commands, direction = read_keys(
        {codes.left: codes.is_down, codes.page_up: codes.is_down, ord("h"): 0}, codes
    )
    assert commands == []
    np.testing.assert_array_equal(direction, [-1.0, 0.0, 1.0])
    # a released key (no KEY_IS_DOWN) does not move the tool
    assert read_keys({codes.right: 4}, codes)[1] is None


def test_oriented_obstacles_are_placed_and_turned_by_the_scene():
    scene = Scene.model_validate({
        "start": [0.0, 0.0, -0.12], "goal": [0.05, 0.0, -0.12],
        "obstacles": [{"class": "plank", "position": [0.03, 0.02, -0.12], "yaw": 90.0},
                      {"class": "can", "position": [0.0, 0.03, -0.12],
                       "orientation": [0.0, 0.70710678, 0.0, 0.70710678]},
                      {"class": "ball", "position": [0.02, -0.03, -0.12]}],
    })
    lay = layout_scene(scene, geometry_for=lambda ob: Box((0.01, 0.06, 0.02)))
    np.testing.assert_allclose(lay.obstacles[0].orientation, [0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)])
    np.testing.assert_allclose(lay.obstacles[1].orientation, scene.obstacles[1].quaternion)
    np.testing.assert_allclose(lay.obstacles[2].orientation, [0.0, 0.0, 0.0, 1.0])
    with World(lay) as world:
        import pybullet as p

        for body, ob in zip(world.obstacle_bodies, lay.obstacles, strict=True):
            pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=world.cid)
            np.testing.assert_allclose(pos, ob.position, atol=1e-9)
            # q and -q are the same rotation
            assert abs(float(np.dot(orn, ob.orientation))) == pytest.approx(1.0, abs=1e-9)
        # the turned plank's long side runs along x: its AABB is 6 cm along x, 1 cm along y
        lo, hi = p.getAABB(world.obstacle_bodies[0], physicsClientId=world.cid)
        np.testing.assert_allclose(np.subtract(hi, lo)[:2], [0.06, 0.01], atol=2e-3)
