"""Simulator rigs: a task's own part of the simulator, for the scenes that have its scene section.

A scene section (:mod:`wary.controller.formats.sections`) says what a task adds to a scene; a
:class:`SimRig` registered under the same name says how the simulator builds and runs it, in
three hooks, each optional but the first:

* ``layout(scene, plane_origin, geometry_for) -> SceneLayout``: where the scene's bodies sit
  (:mod:`wary.sim.layout` calls it instead of its own layout; it may build on
  :func:`wary.sim.layout.plain_layout` and put its own bodies in ``SceneLayout.fixtures`` and
  anything else in ``SceneLayout.extra``);
* ``world(world) -> WorldRig``: built by :class:`wary.sim.world.World` once the table, walls,
  fixtures and obstacles exist; called around every physics step (a tool-held body, the weight
  of loose objects, contact counters) and asked where the obstacles are now;
* ``node(context) -> NodeExtension``: built by the simulator's node (:mod:`wary.sim.node`) for
  the task's own Zenoh keys: extra publishers and subscribers, the messages they carry, what to
  do with them on the loop's thread (the subscribed topics are the rig's ``input_topics``).

Rigs come from the entry-point group ``wary.sim_rigs`` (an installed task)::

    [project.entry-points."wary.sim_rigs"]
    mytask = "my_pkg.sim:RIG"

or from ``RIGS.register(rig)`` (a script, a test). Two rigs of one name are an error. wary.sim never
imports a task: it finds the rig by the scene section's name. The layout records the rig's name
(``SceneLayout.rig``), so that a world built from it in another process (the ``--gui`` window)
finds the same rig.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from wary.controller.base.registry import Registry

if TYPE_CHECKING:
    from wary.controller.formats.scene import Scene
    from wary.sim.layout import GeometryHook, SceneLayout
    from wary.sim.world import World

ENTRY_POINT_GROUP = "wary.sim_rigs"


class WorldRig:
    """A task's bodies and physics in a :class:`~wary.sim.world.World`; the defaults do nothing."""

    def reset(self) -> None:
        """The arm's joints were just teleported (put tool-held bodies back under the tool)."""

    def before_step(self) -> None:
        """Called before every physics step."""

    def after_step(self) -> None:
        """Called after every physics step."""

    def moving_bodies(self) -> list[int]:
        """PyBullet ids of the bodies that move by themselves (a ``--gui`` copy mirrors their poses)."""
        return []

    def positions(self) -> np.ndarray | None:
        """Where each obstacle is now (n, 3), m, ``PSM1_base``; None: every one at its layout position."""
        return None


class NodeExtension:
    """A task's Zenoh endpoints on the simulator's node; the defaults do nothing.

    Subscriber callbacks run on Zenoh's threads: they decode and queue (under their own lock);
    :meth:`apply` acts on the queue on the loop's thread.
    """

    def open(self) -> None:
        """Declare the extension's publishers and subscribers (through its :class:`RigContext`)."""

    def apply(self) -> bool:
        """Act on what the subscribers queued, before the next physics steps; True if obstacles moved."""
        return False

    def publish(self) -> None:
        """Publish alongside ``scene/obstacles`` (at 10 Hz, and right after :meth:`apply` moved obstacles)."""


@dataclass(frozen=True)
class RigContext:
    """What a :class:`NodeExtension` may use of the node.

    Parameters
    ----------
    world: the simulated world (its ``rig`` is the rig's :class:`WorldRig`, if any).
    layout: the scene's layout.
    declare_publisher: ``(topic) -> publisher`` with ``put(bytes)``, on the arm's key for ``topic``.
    declare_subscriber: ``(topic, callback(sample))`` on the arm's key for ``topic``.
    received: ``(topic)``: count a message that arrived.
    drop: ``(topic, reason)``: count and log (rate-limited) a malformed message.
    obstacle_id: ``(index) -> str``, the obstacle's detection id on ``scene/obstacles``.
    sim_time: ``() -> float``, simulated seconds since the start.
    """

    world: World
    layout: SceneLayout
    declare_publisher: Callable[[str], object]
    declare_subscriber: Callable[[str, Callable], object]
    received: Callable[[str], int]
    drop: Callable[[str, str], None]
    obstacle_id: Callable[[int], str]
    sim_time: Callable[[], float]


@dataclass(frozen=True)
class SimRig:
    """A task's simulator hooks for scenes with the section ``name`` (see the module docstring).

    ``input_topics`` are the topics its node extension subscribes to. Every simulator counts the
    input topics of every registered rig in its status document (``received``, ``dropped``,
    ``ignored``), whatever its scene, so that the document's shape depends on the installation,
    not on the scene (a monitor reads the same keys from every simulator).
    """

    name: str
    layout: Callable[[Scene, np.ndarray, GeometryHook], SceneLayout]
    world: Callable[[World], WorldRig] | None = None
    node: Callable[[RigContext], NodeExtension] | None = None
    input_topics: tuple[str, ...] = ()


def rig_input_topics() -> tuple[str, ...]:
    """The input topics of every registered rig, in the order of the rigs' names, each once."""
    out: list[str] = []
    for name in RIGS.names():
        out += [t for t in RIGS.get(name).input_topics if t not in out]
    return tuple(out)


#: The process-wide registry of rigs, keyed by scene-section name.
RIGS: Registry[SimRig] = Registry(ENTRY_POINT_GROUP, "simulator rig")
