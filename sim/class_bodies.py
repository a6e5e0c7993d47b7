"""A scene's objects built with their obstacle classes' geometry (``wary sim --classes DIR``).

By default the simulator builds every object as a sphere (its detected size, else a 1 cm marker,
:func:`wary.sim.layout.default_obstacle_geometry`): enough for a point obstacle, wrong for a tall
one that the instrument's shaft can touch while the tip passes below it. With class folders, each
object takes the geometry its class gives (the built-ins, then the folders' ``obstacle_classes/*.yaml``
in order, as the controller resolves them): sphere, box, cylinder or capsule as that body; a mesh
class as its bounding box (a conservative body: contacts are counted against the box). A class
without geometry keeps the default.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from wary.controller.formats.scene import ObstacleSpec
from wary.obstacle_classes.catalogue import load_catalogue
from wary.sim.layout import Box, Capsule, Cylinder, Geometry, GeometryHook, Sphere, default_obstacle_geometry


def class_geometry_hook(folders: Sequence[str | Path]) -> GeometryHook:
    """The :data:`~wary.sim.layout.GeometryHook` of the built-in classes and those of ``folders``, in order:
    a model directory (its ``obstacle_classes/`` and default class), a folder holding ``obstacle_classes/``
    (demonstrations), or a folder of class YAML files; unknown labels get the default class."""
    model_dir, class_dirs = None, []
    for folder in map(Path, folders):
        if (folder / "skill.yaml").is_file():
            model_dir = folder  # read last, as the controller reads its model's classes
        elif (folder / "obstacle_classes").is_dir():
            class_dirs.append(folder / "obstacle_classes")
        else:
            class_dirs.append(folder)
    catalogue = load_catalogue(model_dir, class_dirs=class_dirs)

    def geometry_for(obstacle: ObstacleSpec) -> Geometry:
        entry = catalogue.resolve(obstacle.class_name)
        g = entry.spec.geometry
        if g is None:
            return default_obstacle_geometry(obstacle)
        if g.type == "sphere":
            return Sphere(float(g.radius))
        if g.type == "box":
            return Box(tuple(float(v) for v in g.size))
        if g.type == "cylinder":
            return Cylinder(float(g.radius), float(g.length))
        if g.type == "capsule":
            return Capsule(float(g.radius), float(g.length))
        half = entry.shape(np.asarray(obstacle.position, float)).local_half_extents
        return Box(tuple(float(2.0 * v) for v in half))

    return geometry_for

