"""The simulator's publishers: the arm's messages, the scene's obstacles and the diagnostics, encoded.

``measured_cp``, ``measured_js`` and ``setpoint_cp`` go out real-time, express, and dropped rather
than queued under congestion (a late pose is worthless); ``operating_state``, ``sim/status`` and the
global ``scene/obstacles`` with Zenoh's defaults. Poses and detections are in ``<arm>_base``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable

import numpy as np
from wary.controller.wire import codec, keys
from wary.sim import kinematics as kin
from wary.sim.arm import Status
from wary.sim.layout import SceneLayout


class Publishers:
    """The node's publishers on ``session``.

    Parameters
    ----------
    session: an open Zenoh session.
    key: (topic, arm) -> the Zenoh key (``arm`` False for a global topic such as ``scene/obstacles``).
    frame_id: ``<arm>_base``.
    """

    def __init__(self, session, key: Callable[..., str], frame_id: str):
        import zenoh

        self.frame_id = frame_id
        fast = {
            "priority": zenoh.Priority.REAL_TIME,
            "express": True,
            "congestion_control": zenoh.CongestionControl.DROP,
        }
        self._pubs: dict[str, object] = {}
        try:
            for topic in (keys.MEASURED_CP, keys.MEASURED_JS, keys.SETPOINT_CP):
                self._pubs[topic] = session.declare_publisher(key(topic), **fast)
            for topic in (keys.OPERATING_STATE, keys.SIM_STATUS):
                self._pubs[topic] = session.declare_publisher(key(topic))
            self._pubs[keys.SCENE_OBSTACLES] = session.declare_publisher(key(keys.SCENE_OBSTACLES, arm=False))
        except BaseException:
            self.close()
            raise

    def _pose(self, q: np.ndarray, stamp: float) -> bytes:
        pos, rot = kin.tip_pose_rows(q)
        return codec.encode_pose_stamped(
            codec.PoseStamped(pos, kin.rotation_rows_to_quaternion(rot), stamp, self.frame_id)
        )

    def joints(self, q: np.ndarray, qd: np.ndarray, q_set: np.ndarray) -> None:
        """``measured_cp`` and ``measured_js`` of joints ``q`` (6,), ``qd`` (6,); ``setpoint_cp`` of ``q_set``."""
        stamp = time.time()
        self._pubs[keys.MEASURED_CP].put(self._pose(q, stamp))
        self._pubs[keys.MEASURED_JS].put(
            codec.encode_joint_state(codec.JointState(kin.JOINT_NAMES, q, qd, (), stamp, ""))
        )
        self._pubs[keys.SETPOINT_CP].put(self._pose(q_set, stamp))

    @staticmethod
    def state_payload(s: Status) -> bytes:
        """An ``operating_state`` of ``s``, stamped now: what :meth:`state` publishes and a query is answered."""
        return codec.encode_operating_state(codec.OperatingState(s.state, s.is_homed, s.is_busy, time.time(), ""))

    def state(self, s: Status) -> None:
        """``operating_state``."""
        self._pubs[keys.OPERATING_STATE].put(self.state_payload(s))

    def obstacles(self, layout: SceneLayout, positions: np.ndarray, ids: list[str]) -> None:
        """``scene/obstacles``: every obstacle of ``layout`` at ``positions`` (n, 3) m, with its detection id,
        its size and its orientation (``bbox.center.orientation``, as the scene gives it)."""
        dets = tuple(
            codec.Detection(ob.class_name, positions[i], ob.size, orientation=ob.orientation, id=ids[i])
            for i, ob in enumerate(layout.obstacles)
        )
        self._pubs[keys.SCENE_OBSTACLES].put(
            codec.encode_detections(codec.DetectionArray(dets, time.time(), self.frame_id))
        )

    def status(self, doc: dict) -> None:
        """``sim/status``: the diagnostics document as JSON."""
        self._pubs[keys.SIM_STATUS].put(codec.encode_string(json.dumps(doc)))

    def close(self) -> None:
        """Undeclare every publisher (idempotent)."""
        for pub in self._pubs.values():
            try:
                pub.undeclare()
            except Exception:
                pass
        self._pubs = {}
