"""A person's sweep replayed in the simulator's world, recording how the loose objects moved.

A demonstration records the tool tip's path; the crumbs it pushes move with it. To give each
demonstration its obstacles' motion (``obstacles[i].motion``, see
:mod:`wary.controller.formats.demonstrations`), the path is played on the simulated arm in the same
PyBullet world ``wary sim`` serves (brush, pan, loose objects with their physics), commanded on the
arm's ``servo_cp`` every 2 ms as the controller would, and each object's position is sampled every
``period`` s, as ``scene/obstacles`` publishes it while a demonstration is recorded.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

PERIOD = 0.1  # s between samples, the simulator's scene/obstacles rate
SETTLE_STEPS = 300  # physics steps for placed objects to come to rest


def record_object_motion(scene, objects: Sequence[tuple[str, np.ndarray]], t: np.ndarray, x: np.ndarray, *,
                         period: float = PERIOD, after: float = 0.5) -> list[np.ndarray]:
    """Each object's positions while the tool follows the path: per object (m, 3) rows ``[t, x, y]`` (s, m, plane).

    Parameters
    ----------
    scene: a sweeping-task scene (:func:`wary.controller.formats.scene.load_scene`): its table, brush and pan;
        its own obstacles are replaced by ``objects``.
    objects: (class, (x, y) m in the plane) of each loose object, placed at rest (yaw 0) before the sweep.
    t: (n,) s, the path's times (the demonstration's clock). x: (n, 2) m, the tool tip in the plane.
    period: s between samples. after: s of samples after the path's end (objects coming to rest).
    """
    from wary.controller.formats.plane import plane_origin_of, to_base, to_plane
    from wary.controller.formats.scene import ObstacleSpec
    from wary.sim import kinematics as kin
    from wary.sim.arm import ArmBehaviour
    from wary.sim.layout import layout_scene
    from wary.sim.world import World

    t = np.asarray(t, float)
    x = np.asarray(x, float)
    specs = tuple(ObstacleSpec.model_validate({"class": c, "position": [float(v) for v in xy]}) for c, xy in objects)
    scene = scene.model_copy(update={"obstacles": specs})
    origin = plane_origin_of(scene)
    layout = layout_scene(scene)
    path3 = to_base(x, origin)
    q0 = kin.inverse_kinematics(path3[0]).q
    world = World(layout, q0=q0)
    out: list[list] = [[] for _ in objects]
    try:
        world.step(SETTLE_STEPS)
        arm = ArmBehaviour(q0, enabled=True, dt=world.time_step)
        now, next_sample = 0.0, 0.0
        end = t[-1] - t[0] + after
        while now <= end + 1e-9:
            if now >= next_sample - 1e-9:
                pos = to_plane(world.obstacle_positions(), origin)
                for i, rows in enumerate(out):
                    rows.append([t[0] + now, *pos[i]])
                next_sample += period
            target = np.array([np.interp(t[0] + now, t, path3[:, i]) for i in range(3)])
            arm.servo_cp(target, now)
            for _ in range(2):
                q, _ = world.joint_state()
                q_set, qd_set = arm.update(q, now)
                world.set_joint_targets(q_set, qd_set)
                world.step()
                now += world.time_step
    finally:
        world.close()
    return [np.array(rows).reshape(-1, 3) for rows in out]
