"""``wary view``: the arm and the controller as a Foxglove WebSocket server (and an MCAP file), in its own process.

It subscribes to ``<arm>/measured_cp``, ``scene/obstacles`` (or ``obstacles_key``),
``controller/status``, ``controller/plan`` and ``controller/nominal`` (:mod:`.inputs`) and, every
frame (``rate``, 20 Hz), sends what changed on the channels of :mod:`.foxglove_messages`:
``/tf`` for every new pose, ``/wary/scene`` (:mod:`.scene`), ``/wary/status`` for every status,
and ``/wary/reward`` (:mod:`.reward`, given a model) when the nominal or the obstacles changed, at
most once a second, and every ``REWARD_REFRESH`` (10 s) for viewers that connect later.

It publishes nothing on Zenoh, so it needs no right to ``put`` behind the hardened router (the
operator's configuration, ``deploy/zenoh/operator.json5``, serves), and the controller does not
know it is there. The WebSocket server listens on ``host`` (127.0.0.1 unless told: anyone who can
reach the port sees the robot's data; there is no authentication).
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from wary.controller.base.errors import InputError
from wary.controller.view.foxglove_messages import (
    ViewChannels,
    cloud_message,
    frame_transforms,
    grid_message,
    scene_update,
)
from wary.controller.view.hint import DEFAULT_PORT
from wary.controller.view.inputs import ViewInbox, view_keys
from wary.controller.view.mcap_file import McapLog
from wary.controller.view.reward import reward_cloud, reward_grid
from wary.controller.view.scene import ViewState, resolve_obstacles
from wary.controller.wire import keys

log = logging.getLogger("wary.view")

REWARD_MIN_PERIOD = 1.0  # s between two reward fields at most
REWARD_REFRESH = 10.0  # s: the field is sent again this often when nothing changed
FIELD_REACH = 0.5  # m: obstacles farther from the nominal's bounding box are left out of the field


@dataclass(frozen=True)
class ViewSettings:
    """Options of ``wary view``.

    Parameters
    ----------
    arm, namespace: the arm's name and the key prefix. obstacles_key: the perception key.
    host, port: where the WebSocket server listens (port 0: any free port; :attr:`ViewNode.port` says which).
    model_dir: the model whose classes and reward field to show, or None (built-in classes, no reward).
    mcap: an MCAP file to write, or None.
    rate: frames per second, Hz. trail_seconds: the trail's length, s. refresh: s between two full scenes.
    """

    arm: str = keys.DEFAULT_ARM
    namespace: str | None = None
    obstacles_key: str = keys.SCENE_OBSTACLES
    host: str = "127.0.0.1"
    port: int = DEFAULT_PORT
    model_dir: str | None = None
    mcap: str | None = None
    rate: float = 20.0
    trail_seconds: float = 5.0
    refresh: float = 2.0


class ViewNode:
    """The view: Zenoh in, Foxglove out. Call :meth:`run`, then :meth:`close`.

    Parameters
    ----------
    settings: the view's options.
    connect, listen, config_file: the Zenoh session (:mod:`wary.controller.wire.session`); a peer
        unless the configuration file says otherwise.
    """

    def __init__(self, settings: ViewSettings, *, connect=(), listen=(), config_file=None):
        import foxglove
        from wary.controller.model.files import read_model
        from wary.controller.wire.session import open_session
        from wary.obstacle_classes.catalogue import load_catalogue

        self.settings = settings
        self.frame_id = f"{settings.arm}_base"
        self.model = read_model(settings.model_dir) if settings.model_dir else None
        self.catalogue = load_catalogue(settings.model_dir)
        self.Q = None if self.model is None else np.diag(np.asarray(self.model.q, float))
        self.state = ViewState(self.catalogue, settings.trail_seconds, settings.refresh)
        self.inbox = ViewInbox(view_keys(settings.arm, settings.namespace, settings.obstacles_key), self.frame_id)
        self.context = foxglove.Context()
        self.channels = ViewChannels(self.context, None if self.model is None else self.model.dim)
        self.errors = 0
        self._stop = threading.Event()
        self._reward_dirty = False
        self._reward_at = -np.inf
        self.last_field = None  # the last reward field sent (RewardGrid or RewardCloud)
        self._session = self.server = self.mcap = None
        try:
            try:
                self.server = foxglove.start_server(name="wary view", host=settings.host, port=settings.port,
                                                    context=self.context)
            except Exception as exc:
                raise InputError(f"cannot serve WebSocket on {settings.host}:{settings.port} ({exc})",
                                 field="--port") from None
            self.mcap = McapLog(settings.mcap, self.context) if settings.mcap else None
            self._session = open_session(list(connect), list(listen), config_file,
                                         mode=None if config_file else "peer")
            self.inbox.declare(self._session)
        except BaseException:
            if self.mcap is not None:
                self.mcap.discard()
                self.mcap = None
            self.close()
            raise
        log.info("serving %s on ws://%s:%d%s", ", ".join(self.channels.topics()), settings.host, self.port,
                 f"; recording to {self.mcap.partial}" if self.mcap else "")

    @property
    def port(self) -> int:
        """The WebSocket server's port."""
        return int(self.server.port)

    def stop(self) -> None:
        """Ask :meth:`run` to return (safe from signal handlers and other threads)."""
        self._stop.set()

    def run(self, duration: float | None = None) -> None:
        """Send frames at ``rate`` until :meth:`stop` (or ``duration`` s)."""
        period = 1.0 / self.settings.rate
        t_end = None if duration is None else time.monotonic() + duration
        next_frame = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            if t_end is not None and now >= t_end:
                break
            if now < next_frame:
                self._stop.wait(next_frame - now)
                continue
            next_frame = max(next_frame + period, now)
            self.step(now, time.time())

    def step(self, now: float, wall: float) -> None:
        """One frame at ``now`` (s, monotonic; ``wall``: s since the epoch, the messages' stamps)."""
        try:
            self._frame(now, wall)
        except Exception:  # the view must outlive whatever it is shown
            self.errors += 1
            if self.errors == 1:
                log.exception("a frame failed (said once; counted in the exit summary)")
        if self.mcap is not None:
            self.mcap.tick(now)

    def _frame(self, now: float, wall: float) -> None:
        rec, st, ch = self.inbox.take(), self.state, self.channels
        if rec.pose is not None:
            st.on_pose(rec.pose.position, now)
            ch.tf.log(frame_transforms(rec.pose.position, rec.pose.orientation, self.frame_id, wall))
        if rec.obstacles is not None and st.on_obstacles(resolve_obstacles(rec.obstacles.detections, self.catalogue)):
            self._reward_dirty = True
        if rec.status is not None:
            st.on_status(rec.status)
            ch.status.log(rec.status_text.encode("utf-8"))
        if rec.plan is not None:
            st.on_plan(rec.plan, now)
        if rec.nominal is not None:
            st.on_nominal(rec.nominal)
            self._reward_dirty = True
        st.expire(now)
        changed, gone = st.take_update(now)
        if changed or gone:
            ch.scene.log(scene_update(changed, gone, self.frame_id, wall))
        self._send_reward(now, wall)

    def _send_reward(self, now: float, wall: float) -> None:
        nominal = self.state.nominal
        if self.channels.reward is None or nominal is None or len(nominal.positions) < 2:
            return
        due = now - self._reward_at >= (REWARD_MIN_PERIOD if self._reward_dirty else REWARD_REFRESH)
        if not due:
            return
        self._reward_dirty = False
        self._reward_at = now
        path = nominal.positions
        lo, hi = path.min(axis=0) - FIELD_REACH, path.max(axis=0) + FIELD_REACH
        near = [o for o in self.state.obstacles if np.all(o.position >= lo) and np.all(o.position <= hi)]
        labels = [o.label for o in near]
        positions = np.array([o.position for o in near], float).reshape(-1, 3)
        if self.model.dim == 2:
            self.last_field = reward_grid(path, labels, positions, self.catalogue, self.Q)
            self.channels.reward.log(grid_message(self.last_field, self.frame_id, wall))
        else:
            self.last_field = reward_cloud(path, labels, positions, self.catalogue, self.Q)
            self.channels.reward.log(cloud_message(self.last_field, self.frame_id, wall))

    def summary(self) -> dict:
        """What the view received and dropped, per input, and how many frames failed."""
        return {"received": self.inbox.received.snapshot(), "dropped": self.inbox.dropped_snapshot(),
                "errors": self.errors}

    def close(self) -> Path | None:
        """Stop serving, finish the MCAP file (returns where it is, or None), close the session."""
        self.inbox.close()
        if self._session is not None:
            try:
                self._session.close()
            except Exception:
                pass
            self._session = None
        final = None
        if self.mcap is not None:
            final = self.mcap.close()
            if final != self.mcap.path:
                log.warning("%s appeared meanwhile: the log stays %s", self.mcap.path, final)
            self.mcap = None
        if self.server is not None:
            self.server.stop()
            self.server = None
        return final
