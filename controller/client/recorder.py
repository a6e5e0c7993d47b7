"""Recording a demonstration from a running arm over Zenoh: what ``wary record`` runs.

:class:`ArmRecorder` subscribes to ``<arm>/measured_cp`` and ``scene/obstacles`` and collects them
into a :class:`~wary.controller.formats.recording.Recording` (the pure part: trimming, thinning,
projecting onto a plane); :func:`record_demonstration` waits for the arm, records until a duration
or a stop request, and writes ``NAME.csv`` and ``NAME.yaml`` atomically with
:func:`~wary.controller.formats.demonstrations.write_demonstration`, so that an interruption
leaves either the whole demonstration or none.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from wary.controller.base.errors import InputError
from wary.controller.formats.demonstrations import write_demonstration
from wary.controller.formats.recording import Recording
from wary.controller.wire import codec, keys
from wary.controller.wire.counters import Counters
from wary.controller.wire.errors import DecodeError
from wary.controller.wire.session import open_session

log = logging.getLogger("wary.record")

POLL = 0.02  # s between looks at the stop request and the clock
REPORT_PERIOD = 1.0  # s between progress lines while recording


def next_free_name(directory: Path, prefix: str = "demo_") -> str:
    """The first ``demo_NNN`` with no ``.yaml`` or ``.csv`` in ``directory``."""
    i = 1
    while (directory / f"{prefix}{i:03d}.yaml").exists() or (directory / f"{prefix}{i:03d}.csv").exists():
        i += 1
    return f"{prefix}{i:03d}"


class ArmRecorder:
    """A Zenoh session subscribed to one arm's ``measured_cp`` and to ``scene/obstacles``.

    Parameters
    ----------
    connect, listen, config_file: the network (:func:`wary.controller.wire.session.open_session`).
    arm: the arm's name, the first part of its keys. namespace: a key prefix, or None.
    """

    def __init__(self, connect: Sequence[str] = (), listen: Sequence[str] = (), config_file=None, *,
                 arm: str = keys.DEFAULT_ARM, namespace: str | None = None):
        self.cp_key = keys.key(arm, keys.MEASURED_CP, namespace=namespace)
        obstacles_key = keys.key(None, keys.SCENE_OBSTACLES, namespace=namespace)
        self.recording = Recording()
        self.dropped = Counters(("measured_cp", "scene/obstacles"))
        self._first = threading.Event()
        self.session = open_session(connect, listen, config_file)
        try:
            self._subs = [
                self.session.declare_subscriber(self.cp_key, self._on_pose),
                self.session.declare_subscriber(obstacles_key, self._on_obstacles),
            ]
        except BaseException:
            self.session.close()
            raise

    def _on_pose(self, sample) -> None:
        try:
            msg = codec.decode_pose_stamped(sample.payload.to_bytes())
        except DecodeError:
            self.dropped.bump("measured_cp")
            return
        if self.recording.add_pose(msg.stamp, np.asarray(msg.position), msg.frame_id):
            self._first.set()

    def _on_obstacles(self, sample) -> None:
        try:
            self.recording.set_detections(codec.decode_detections(sample.payload.to_bytes()))
        except DecodeError:
            self.dropped.bump("scene/obstacles")

    def wait_for_arm(self, timeout: float, stop: threading.Event) -> None:
        """Return once a ``measured_cp`` was kept; InputError after ``timeout`` s or on ``stop``."""
        t_wait = time.monotonic()
        while not self._first.is_set():
            if stop.is_set():
                raise InputError(f"interrupted before any measured_cp arrived on {self.cp_key}", field="measured_cp")
            if time.monotonic() - t_wait > timeout:
                raise InputError(
                    f"no measured_cp arrived on {self.cp_key} within {timeout:g} s: is the arm (wary sim, or "
                    "zenoh-bridge-ros2dds in front of a dVRK) running and reachable?",
                    field="measured_cp",
                )
            time.sleep(POLL)

    def record(self, duration: float | None, stop: threading.Event) -> None:
        """Keep recording for ``duration`` s (None: until ``stop``), logging the progress every second."""
        t_start = time.monotonic()
        next_report = t_start + REPORT_PERIOD
        while not stop.is_set():
            now = time.monotonic()
            if duration is not None and now - t_start >= duration:
                break
            if now >= next_report:
                log.info("recording: %.1f s, %d samples", self.recording.duration, len(self.recording))
                next_report = now + REPORT_PERIOD
            time.sleep(POLL)

    def close(self) -> None:
        """Stop listening and close the session (what was recorded stays in :attr:`recording`)."""
        try:
            for sub in self._subs:
                sub.undeclare()
        finally:
            self.session.close()

    def __enter__(self) -> ArmRecorder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def record_demonstration(
    directory: Path,
    name: str,
    *,
    connect: Sequence[str] = (),
    listen: Sequence[str] = (),
    config_file=None,
    arm: str = keys.DEFAULT_ARM,
    namespace: str | None = None,
    wait: float,
    duration: float | None,
    stop: threading.Event,
    dims: int,
    plane_origin: np.ndarray | None,
    rate: float | None,
    trim: bool,
) -> Path:
    """Record the arm into ``directory/name.yaml`` (+ ``.csv``); returns the YAML's path.

    Parameters
    ----------
    directory, name: where the demonstration goes. connect, listen, config_file, arm, namespace:
        see :class:`ArmRecorder`.
    wait: fail (InputError) if no ``measured_cp`` arrives within this many seconds.
    duration: record this many seconds; None records until ``stop`` is set.
    stop: set it (e.g. on SIGINT) to end the recording; the demonstration is still written.
    dims, plane_origin, rate, trim: see :meth:`~wary.controller.formats.recording.Recording.demonstration`.
    """
    with ArmRecorder(connect, listen, config_file, arm=arm, namespace=namespace) as recorder:
        recorder.wait_for_arm(wait, stop)
        log.info("recording %s into %s (%s)", recorder.cp_key, directory / name,
                 f"{duration:g} s" if duration else "Ctrl-C to stop")
        recorder.record(duration, stop)
    rec = recorder.recording
    demo = rec.demonstration(dims=dims, plane_origin=plane_origin, rate=rate, trim=trim)
    if rec.obstacle_changes:
        log.warning("scene/obstacles changed %d times while recording; the last one is written", rec.obstacle_changes)
    path = write_demonstration(directory, name, demo.t, demo.x, demo.obstacles, demo.frame)
    log.info("wrote %s: %d samples over %.2f s, %d obstacles, %d-D (dropped %s, skipped %d)", path, len(demo.t),
             float(demo.t[-1]), len(demo.obstacles), dims, recorder.dropped.snapshot(), rec.skipped)
    return path
