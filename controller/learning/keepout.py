"""The keep-out check ``wary learn`` makes before fitting: do the demonstrations pass where the controller stops?

The controller makes a protective stop when its planned path brings the tool within an obstacle's
keep-out: the class's geometry inflated by its safety margin, against the tool's tip sphere (and,
in 3-D, its shaft back to the remote centre of motion), the FCL check of
:class:`wary.controller.geometry.collision.CollisionWorld`. A class whose own demonstrations pass
inside that keep-out cannot be run as it was taught: every motion would stop where the person
went. Usually the class's geometry or margin came from somewhere the user did not mean (a
built-in class that happens to share the label), so the check runs before the fit, on the very
demonstrations, with the catalogue the model will run with.

:func:`demonstrated_clearances` measures, per class, the smallest clearance over its
demonstrations (the same check the controller makes of a plan, applied to the demonstrated path);
:func:`keepout_problems` turns those inside the keep-out into one line each: the demonstrated
distance, the keep-out, where it came from and how to change it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from wary.controller.base.errors import InputError
from wary.controller.formats.demonstrations import Demonstration
from wary.controller.geometry.collision import SHAFT, CollisionWorld, ToolModel
from wary.controller.geometry.shapes import Shape, embed, rotation_of
from wary.obstacle_classes.catalogue import ClassCatalogue


@dataclass(frozen=True)
class ClassClearance:
    """The closest a class's demonstrations come to its keep-out.

    Parameters
    ----------
    cls: the class. demo: the demonstration where it happens. part: "tip" or "shaft".
    clearance: m from the tool part to the keep-out (geometry inflated by the margin; <= 0: inside).
    centre_distance: m from the object's centre to the tool part (tip point, or the shaft's axis).
    extent: m from the object's centre to its geometry's surface, towards the tool part.
    margin: the class's safety margin, m. part_radius: the tip's or the shaft's radius, m.
    geometry: the class's geometry as text (``sphere r 15.0 mm``; ``point`` when it has none).
    checked: False for a class the collision check leaves out (``collision_check: false``).
    source: where the geometry and the margin came from (``built-in (file)``, ...; ``default``).
    """

    cls: str
    demo: str
    part: str
    clearance: float
    centre_distance: float
    extent: float
    margin: float
    part_radius: float
    geometry: str
    checked: bool
    source: str

    @property
    def keepout(self) -> float:
        """m from the object's centre, along the closest approach, at which the controller stops."""
        return self.extent + self.margin + self.part_radius

    @property
    def inside(self) -> bool:
        return self.checked and self.clearance <= 0.0


def geometry_text(shape: Shape, detected: bool = False) -> str:
    """A shape in words, mm: ``sphere r 15.0 mm``, ``box 30 x 30 x 40 mm``, ``point``."""
    d = 1000 * shape.dims
    if shape.kind == "sphere":
        text = "point" if d[0] == 0 else f"sphere r {d[0]:.1f} mm"
    elif shape.kind == "box":
        text = "box " + " x ".join(f"{2 * v:.0f}" for v in d) + " mm"
    elif shape.kind in ("cylinder", "capsule"):
        text = f"{shape.kind} r {d[0]:.1f} mm, length {2 * d[1]:.0f} mm"
    else:
        text = "mesh"
    return text + (" (the detected box)" if detected else "")


def provenance_text(provenance: str) -> str:
    """A catalogue provenance (``built-in (FILE)``, ``supplied (FILE)``, ``default``) in words."""
    origin, _, source = provenance.partition(" (")
    source = source[:-1]
    if origin == "built-in":
        return f"the built-in class {source}"
    if origin in ("supplied", "model"):
        return source
    if origin == "plugin":
        return source
    return "the defaults"


def _source(entry) -> str:
    if entry is None:
        return "the defaults (no class of this name: a point, no margin)"
    g, m = entry.provenance.get("geometry", "default"), entry.provenance.get("safety_margin", "default")
    if g == m:
        return provenance_text(g)
    return f"{provenance_text(g)} (geometry) and {provenance_text(m)} (safety margin)"


def _nearest_on_part(part: int, p: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The point of the tool part's axis nearest the centre c: the tip p, or on the shaft from p to the RCM (origin)."""
    if part != SHAFT:
        return p
    s = float(np.clip(c @ p / max(float(p @ p), 1e-18), 0.0, 1.0))
    return s * p


def surface_extent(shape: Shape, direction: np.ndarray) -> float:
    """m from the shape's centre to its surface along ``direction`` (3,), by bisection on FCL distances."""
    u = np.asarray(direction, float)
    n = float(np.linalg.norm(u))
    u = u / n if n > 1e-12 else np.array([1.0, 0.0, 0.0])
    probe = CollisionWorld([shape], np.zeros(1), ToolModel(tip_radius=1e-9, shaft=False), 3)
    lo, hi = 0.0, shape.bounding_radius + 1e-3
    for _ in range(40):  # to 1e-15 m of the bound: far below anything a report shows
        mid = 0.5 * (lo + hi)
        if probe.clearance(0, shape.centre + mid * u, 0) > 0.0:
            hi = mid
        else:
            lo = mid
    return hi if shape.bounding_radius > 0 else 0.0


def demonstrated_clearances(demos: Sequence[Demonstration], catalogue: ClassCatalogue,
                            tool: ToolModel | None = None) -> dict[str, ClassClearance]:
    """Per class named in ``demos``, its demonstrations' closest approach to its keep-out.

    A label the catalogue does not know is a point with no margin (what a learned class of that
    name will be): only the tool's own radius keeps it away. Detected sizes shape classes without
    geometry or with a box, as in the controller.

    Parameters
    ----------
    demos: the demonstrations (2-D: the tip in the task plane; 3-D: tip and shaft, in ``PSM1_base``).
    catalogue: the classes the model will run with (built-ins, plugins, the class folders).
    tool: the tool's collision geometry (the controller's by default).
    """
    tool = tool or ToolModel()
    out: dict[str, ClassClearance] = {}
    for demo in demos:
        for ob in demo.obstacles:
            entry = catalogue.entries.get(ob.class_name)
            size = np.asarray(ob.size, float) if ob.size is not None and np.any(np.asarray(ob.size) > 0) else None
            position = np.asarray(ob.position, float)
            rotation = rotation_of(ob.quaternion) if ob.oriented else None
            shape = entry.shape(position, size, rotation) if entry is not None else Shape.point(embed(position))
            margin = float(entry.spec.safety_margin) if entry is not None else 0.0
            checked = bool(entry.spec.collision_check) if entry is not None else True
            world = CollisionWorld([shape], np.array([margin]), tool, demo.dim)
            res = world.check(demo.x)
            part = SHAFT if res.min_part == "shaft" else 0
            q = _nearest_on_part(part, embed(demo.x[res.min_step]), shape.centre)
            found = ClassClearance(
                ob.class_name, demo.name, res.min_part, float(res.min_clearance),
                float(np.linalg.norm(q - shape.centre)), surface_extent(shape, q - shape.centre), margin,
                tool.shaft_radius if part == SHAFT else tool.tip_radius,
                geometry_text(shape, detected=size is not None and (entry is None or entry.spec.geometry is None
                                                                    or entry.spec.geometry.type == "box")),
                checked, _source(entry))
            best = out.get(ob.class_name)
            if best is None or found.clearance < best.clearance:
                out[ob.class_name] = found
    return out


def keepout_problem(c: ClassClearance, class_folder: Path | None) -> str:
    """One line: the class's demonstrated distance, its keep-out, where it came from, how to change it."""
    who = "the instrument's shaft" if c.part == "shaft" else "the tool tip"
    extent = c.extent
    own = None if class_folder is None else class_folder / f"{c.cls}.yaml"
    if own is not None and str(own) in c.source:  # already the user's own class: the fix is there
        fix = f"edit its geometry or safety_margin in {own}"
    else:
        target = own if own is not None else "obstacle_classes/<class>.yaml beside the demonstrations"
        fix = f"give {c.cls!r} its own geometry and safety_margin in {target}, or label these objects differently"
    if c.centre_distance <= extent + c.part_radius:  # the tool went onto the object itself
        fix += " (collision_check: false if the tool is meant to touch them)"
    return (f"{c.cls}: the demonstrations bring {who} {1000 * c.centre_distance:.1f} mm from its centre "
            f"({c.demo}), inside its keep-out of {1000 * c.keepout:.1f} mm there ({c.geometry}: {1000 * extent:.1f} mm "
            f"+ safety margin {1000 * c.margin:.1f} mm + {c.part} radius {1000 * c.part_radius:.1f} mm), "
            f"from {c.source}; {fix}")


def keepout_problems(clearances: dict[str, ClassClearance], class_folder: Path | None = None) -> list[str]:
    """One line per class whose demonstrations pass inside its keep-out (:func:`keepout_problem`), by name.

    class_folder: the demonstrations' own ``obstacle_classes/`` (where the fix goes), or None.
    """
    return [keepout_problem(c, class_folder) for _, c in sorted(clearances.items()) if c.inside]


class KeepOutError(InputError):
    """The demonstrations of some classes pass inside their keep-out: the message has one line per class."""


def check_keepouts(demos: Sequence[Demonstration], catalogue: ClassCatalogue,
                   class_folder: Path | None = None) -> dict[str, ClassClearance]:
    """The demonstrated clearances (:func:`demonstrated_clearances`); a :class:`KeepOutError` if any class's
    demonstrations pass inside its keep-out (the message names the demonstrations' folder, then one line per class).

    class_folder: where the demonstrations' own classes go (named in the fix).
    """
    clearances = demonstrated_clearances(demos, catalogue)
    problems = keepout_problems(clearances, class_folder)
    if problems:
        folder = demos[0].source.parent if demos and demos[0].source is not None else None
        n = len(problems)
        raise KeepOutError(f"the demonstrations pass inside the keep-out of {n} class{'es' if n > 1 else ''}, "
                           "where the controller would make a protective stop:\n  " + "\n  ".join(problems),
                           file=folder)
    return clearances
