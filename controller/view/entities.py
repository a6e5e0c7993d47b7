"""Scene entities as plain data: what ``/wary/scene`` shows, before any Foxglove type.

An :class:`Entity` is an id, string metadata and primitives, all in one frame (``PSM1_base``).
The WebSocket/MCAP output (:mod:`.foxglove_messages`) and the matplotlib top view
(:mod:`.top_view`) draw the same entities.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

RGBA = tuple[float, float, float, float]

#: primitive kinds
SPHERE, CUBE, CYLINDER, LINE, TRIANGLES, TEXT = "sphere", "cube", "cylinder", "line", "triangles", "text"
KINDS = (SPHERE, CUBE, CYLINDER, LINE, TRIANGLES, TEXT)


@dataclass(frozen=True)
class Primitive:
    """One drawable part of an entity, axis-aligned in the entity's frame.

    Parameters
    ----------
    kind: one of :data:`KINDS`.
    colour: RGBA in [0, 1].
    centre: (3,) m, the centre of a sphere, cube or cylinder, or where a text stands.
    size: (3,) m, full extents: a sphere's diameters, a cube's edges, a cylinder's diameters and
        length (its axis along z).
    points: (n, 3) m, a line strip's points, or a triangle list's vertices (three per triangle).
    thickness: a line's width, m.
    text: a text's content.
    """

    kind: str
    colour: RGBA
    centre: np.ndarray = field(default_factory=lambda: np.zeros(3))
    size: np.ndarray = field(default_factory=lambda: np.zeros(3))
    points: np.ndarray | None = None
    thickness: float = 0.0
    text: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"primitive: unknown kind {self.kind!r}")
        object.__setattr__(self, "centre", np.asarray(self.centre, float).reshape(3))
        object.__setattr__(self, "size", np.asarray(self.size, float).reshape(3))
        if self.points is not None:
            object.__setattr__(self, "points", np.asarray(self.points, float).reshape(-1, 3))


@dataclass(frozen=True)
class Entity:
    """A named thing in the scene: ``id`` (unique in the scene), ``metadata`` (string pairs), its primitives."""

    id: str
    primitives: tuple[Primitive, ...]
    metadata: dict[str, str] = field(default_factory=dict)
