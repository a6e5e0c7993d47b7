"""The ``--gui`` window, in a child process, so that rendering never slows the 1 kHz physics.

PyBullet's GUI makes every API call wait for the render thread (about 15 ms each with software
OpenGL). The simulator therefore steps a headless (DIRECT) world and a child process shows a
copy of it: the parent sends the joint positions, the child poses its copy, renders, and sends
back the keyboard events (see ``sim/teleop.py``). At most one pose is in flight, so a slow window
only lowers its own frame rate.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import time

import numpy as np
from wary.controller.base.errors import InputError
from wary.sim.layout import SceneLayout

FRAME_PERIOD = 1.0 / 60.0  # s, the window's maximum frame rate
STARTUP_TIMEOUT = 30.0  # s to open the window


def _viewer_main(conn, layout: SceneLayout | None, q0: np.ndarray) -> None:  # pragma: no cover
    from wary.sim.world import World

    try:
        world = World(layout, gui=True, q0=q0)
    except Exception as exc:
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
        return
    conn.send(("ready", ""))
    p, cid = world._p, world.cid
    try:
        while True:
            q = None
            poses = None
            while conn.poll():
                msg = conn.recv()
                if msg is None:
                    return
                q, poses = msg if isinstance(msg, tuple) else (msg, None)
            if q is not None:
                p.resetJointStatesMultiDof(
                    world.arm, world.joint_indices, [[float(v)] for v in q], physicsClientId=cid
                )
                if poses is not None:
                    world.set_body_poses(poses)
                conn.send(world.keyboard_events())
            time.sleep(FRAME_PERIOD)
    except (EOFError, BrokenPipeError, OSError):
        return
    finally:
        world.close()


class Viewer:
    """A PyBullet window of the scene and the arm: :meth:`show` poses it, :meth:`events` reads keys.

    Parameters
    ----------
    layout: the scene's bodies, or None.
    q0: (6,) initial joints.
    """

    def __init__(self, layout: SceneLayout | None, q0: np.ndarray):
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(
            target=_viewer_main, args=(child, layout, np.asarray(q0)), daemon=True
        )
        self._proc.start()
        child.close()
        reply = ("error", "the viewer process ended before opening its window")
        try:
            if self._conn.poll(STARTUP_TIMEOUT):
                reply = self._conn.recv()
        except (EOFError, OSError):
            pass
        if reply[0] != "ready":
            self.close()
            raise InputError(
                f"cannot open the PyBullet window (is there a display?): {reply[1]}", field="--gui"
            )
        self._in_flight = False
        self._latest: dict[int, int] = {}  # the last frame's events: which keys are held
        self._triggered: dict[int, int] = {}  # presses since the last events() call

    def alive(self) -> bool:
        return self._proc.is_alive()

    def show(self, q: np.ndarray, poses=None) -> None:
        """Send joints (6,) to the window unless it is still drawing the previous ones.

        ``poses`` (from :meth:`wary.sim.world.World.body_poses`) also moves the bodies that move on
        their own (a simulator rig's, e.g. a tool-held body and loose objects).
        """
        self._collect()
        if not self._in_flight and self.alive():
            try:
                q = np.asarray(q, dtype=float).copy()
                self._conn.send(q if poses is None else (q, poses))
                self._in_flight = True
            except (BrokenPipeError, OSError):
                pass

    def _collect(self) -> None:
        try:
            while self._conn.poll():
                events = self._conn.recv()
                self._in_flight = False
                self._latest = events
                for k, v in events.items():
                    self._triggered[k] = self._triggered.get(k, 0) | v
        except (EOFError, OSError):
            self._in_flight = False

    def events(self) -> dict[int, int]:
        """Keys held in the latest frame, plus every flag seen since the last call.

        Returns ``{key code: PyBullet flags}``; a held key stays reported until a newer frame
        says it was released.
        """
        self._collect()
        out = dict(self._latest)
        for k, v in self._triggered.items():
            out[k] = out.get(k, 0) | v
        self._triggered = {}
        return out

    def close(self) -> None:
        """Close the window and end the child process."""
        with contextlib.suppress(BrokenPipeError, OSError):
            self._conn.send(None)
        self._proc.join(3.0)
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(2.0)
        self._conn.close()
