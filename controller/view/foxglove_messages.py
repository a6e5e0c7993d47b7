"""The view's Foxglove channels and messages (``foxglove-sdk``): entities, the reward field, frames, status.

Topics and schemas (protobuf unless said):

| topic | schema | what |
|---|---|---|
| ``/tf`` | ``foxglove.FrameTransforms`` | ``<arm>_base`` -> ``tool``: the measured tip pose |
| ``/wary/scene`` | ``foxglove.SceneUpdate`` | the entities of :mod:`.scene` (changes; all every 2 s) |
| ``/wary/reward`` | ``foxglove.Grid`` (planar) or ``foxglove.PointCloud`` (3-D) | :mod:`.reward` (float32 fields) |
| ``/wary/status`` | JSON, schema ``wary.ControllerStatus`` | ``controller/status`` as the controller sent it |

Timestamps are the view's wall clock when it sent the message; an entity's metadata keeps the
stamps of what it shows (``plan``: ``stamp``, the ``controller/plan`` header stamp).
"""

from __future__ import annotations

import numpy as np
from wary.controller.view.entities import CUBE, CYLINDER, LINE, SPHERE, TEXT, TRIANGLES, Entity, Primitive
from wary.controller.view.reward import RewardCloud, RewardGrid

TF_TOPIC = "/tf"
SCENE_TOPIC = "/wary/scene"
REWARD_TOPIC = "/wary/reward"
STATUS_TOPIC = "/wary/status"
TOOL_FRAME = "tool"

#: the JSON schema of ``/wary/status`` (the document: docs/wire.md, "The controller/status document")
STATUS_SCHEMA = {
    "title": "wary.ControllerStatus",
    "description": "controller/status of wary run, as sent (docs/wire.md)",
    "type": "object",
    "properties": {
        "state": {"type": "string", "enum": ["idle", "moving", "holding", "stopped", "fault"]},
        "reason": {"type": "string"},
        "goal": {"type": ["array", "null"], "items": {"type": "number"}},
        "distance_to_goal_m": {"type": ["number", "null"]},
        "obstacles": {"type": "array"},
        "loop": {"type": "object"},
        "seq": {"type": "integer"},
        "stamp": {"type": "number"},
    },
    "required": ["state"],
}


def _fg():
    import foxglove.messages as m

    return m


def timestamp(t: float):
    """A ``foxglove`` timestamp of ``t`` (s since the epoch)."""
    return _fg().Timestamp.from_epoch_secs(float(t))


def _pose(m, centre=(0.0, 0.0, 0.0), q=(0.0, 0.0, 0.0, 1.0)):
    return m.Pose(position=m.Vector3(x=float(centre[0]), y=float(centre[1]), z=float(centre[2])),
                  orientation=m.Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))


def _colour(m, c):
    return m.Color(r=float(c[0]), g=float(c[1]), b=float(c[2]), a=float(c[3]))


def _vec(m, v):
    return m.Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _points(m, pts: np.ndarray):
    return [m.Point3(x=x, y=y, z=z) for x, y, z in np.asarray(pts, float).tolist()]


def _add(m, p: Primitive, parts: dict[str, list]) -> None:
    if p.kind in (SPHERE, CUBE):
        make, part = (m.SpherePrimitive, "spheres") if p.kind == SPHERE else (m.CubePrimitive, "cubes")
        parts[part].append(make(pose=_pose(m, p.centre), size=_vec(m, p.size), color=_colour(m, p.colour)))
    elif p.kind == CYLINDER:
        parts["cylinders"].append(m.CylinderPrimitive(pose=_pose(m, p.centre), size=_vec(m, p.size), bottom_scale=1.0,
                                                      top_scale=1.0, color=_colour(m, p.colour)))
    elif p.kind == LINE:
        parts["lines"].append(m.LinePrimitive(type=m.LinePrimitiveLineType.LineStrip, pose=_pose(m),
                                              thickness=float(p.thickness), scale_invariant=False,
                                              points=_points(m, p.points), color=_colour(m, p.colour)))
    elif p.kind == TRIANGLES:
        parts["triangles"].append(m.TriangleListPrimitive(pose=_pose(m), points=_points(m, p.points),
                                                          color=_colour(m, p.colour)))
    elif p.kind == TEXT:
        parts["texts"].append(m.TextPrimitive(pose=_pose(m, p.centre), billboard=True, font_size=14.0,
                                              scale_invariant=True, color=_colour(m, p.colour), text=p.text))


def scene_entity(e: Entity, frame_id: str, t: float):
    """A ``foxglove.SceneEntity`` of ``e`` in ``frame_id`` at ``t`` (s since the epoch); it lives until replaced."""
    m = _fg()
    parts: dict[str, list] = {k: [] for k in ("spheres", "cubes", "cylinders", "lines", "triangles", "texts")}
    for p in e.primitives:
        _add(m, p, parts)
    meta = [m.KeyValuePair(key=k, value=v) for k, v in e.metadata.items()]
    return m.SceneEntity(timestamp=timestamp(t), frame_id=frame_id, id=e.id, frame_locked=False, metadata=meta,
                         **parts)


def scene_update(entities: list[Entity], deleted: list[str], frame_id: str, t: float):
    """A ``foxglove.SceneUpdate`` replacing ``entities`` and deleting the ids ``deleted``."""
    m = _fg()
    gone = [m.SceneEntityDeletion(timestamp=timestamp(t), type=m.SceneEntityDeletionType.MatchingId, id=i)
            for i in deleted]
    return m.SceneUpdate(deletions=gone, entities=[scene_entity(e, frame_id, t) for e in entities])


def frame_transforms(position: np.ndarray, orientation: np.ndarray, parent: str, t: float):
    """``foxglove.FrameTransforms``: ``parent`` -> ``tool`` at the tip ``position`` (3,) m, ``orientation`` xyzw."""
    m = _fg()
    q = np.asarray(orientation, float)
    if not np.linalg.norm(q) > 0:
        q = np.array([0.0, 0.0, 0.0, 1.0])
    tf = m.FrameTransform(timestamp=timestamp(t), parent_frame_id=parent, child_frame_id=TOOL_FRAME,
                          translation=_vec(m, position), rotation=m.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))
    return m.FrameTransforms(transforms=[tf])


def _fields(m, names: tuple[str, ...], first_offset: int = 0):
    f32 = m.PackedElementFieldNumericType.Float32
    return [m.PackedElementField(name=n, offset=first_offset + 4 * i, type=f32) for i, n in enumerate(names)]


def grid_message(grid: RewardGrid, frame_id: str, t: float):
    """``foxglove.Grid`` of a planar reward field (cells of two float32: ``reward``, ``obstacle_reward``)."""
    m = _fg()
    cols = grid.reward.shape[1]
    data = np.stack([grid.reward, grid.obstacle_reward], axis=-1).astype("<f4")
    return m.Grid(timestamp=timestamp(t), frame_id=frame_id, pose=_pose(m, grid.origin), column_count=cols,
                  cell_size=m.Vector2(x=grid.cell, y=grid.cell), row_stride=cols * 8, cell_stride=8,
                  fields=_fields(m, ("reward", "obstacle_reward")), data=data.tobytes())


def cloud_message(cloud: RewardCloud, frame_id: str, t: float):
    """``foxglove.PointCloud`` of a 3-D reward field (x, y, z, ``reward``, ``obstacle_reward``, all float32)."""
    m = _fg()
    data = np.column_stack([cloud.points, cloud.reward, cloud.obstacle_reward]).astype("<f4")
    return m.PointCloud(timestamp=timestamp(t), frame_id=frame_id, pose=_pose(m), point_stride=20,
                        fields=_fields(m, ("x", "y", "z", "reward", "obstacle_reward")), data=data.tobytes())


class ViewChannels:
    """The view's channels in one ``foxglove.Context`` (every sink of it, server and MCAP file, gets all).

    ``dim``: the model's dimension (2: ``/wary/reward`` is a Grid, 3: a PointCloud), or None: no
    ``/wary/reward`` channel (no model given).
    """

    def __init__(self, context, dim: int | None):
        import foxglove
        from foxglove.channels import FrameTransformsChannel, GridChannel, PointCloudChannel, SceneUpdateChannel

        self.tf = FrameTransformsChannel(TF_TOPIC, context=context)
        self.scene = SceneUpdateChannel(SCENE_TOPIC, context=context)
        self.reward = None if dim is None else (GridChannel if dim == 2 else PointCloudChannel)(REWARD_TOPIC,
                                                                                                 context=context)
        self.status = foxglove.Channel(STATUS_TOPIC, schema=STATUS_SCHEMA, context=context)

    def topics(self) -> list[str]:
        return [c.topic() for c in (self.tf, self.scene, self.reward, self.status) if c is not None]

    def close(self) -> None:
        for c in (self.tf, self.scene, self.reward, self.status):
            if c is not None:
                c.close()
