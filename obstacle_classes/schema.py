"""The obstacle-class YAML schema (docs/formats.md, "Obstacle classes"), validated with pydantic.

```yaml
name: cat                  # the class label perception reports
plugin: gaussian           # a registered plugin name, never an import path
parameters:                # validated by the plugin's own schema
  weight: 40.0
  covariance: [[0.0009, 0.0], [0.0, 0.0009]]   # m^2
geometry:                  # optional; absent = a point obstacle (or the detected bounding box)
  type: sphere             # sphere | box | cylinder | capsule | mesh
  radius: 0.02             # m
safety_margin: 0.005       # m, added to the geometry in collision checks
feature: surface           # optional: surface (default), radial, centre or push
collision_check: true      # optional: false for objects the robot is meant to touch
standoff: 0.0              # optional, m, with feature centre or push: aim this far behind the object
catch: 0.0                 # optional, m, with feature push: half-width of the line behind it
instrument: false          # optional, with feature centre: in 3-D the term acts on the whole instrument
learned: false             # optional: true = no parameters here, the reward is what `wary learn` fits
```

Geometry is expressed in the object's frame: its own axes (the detection's orientation; the arm
base frame's without one), centred on the detected position: ``box.size`` is the full extent
(x, y, z); ``cylinder`` and ``capsule`` have their axis along z (``length`` is the cylinder's
full height, the capsule's segment length without its caps); a ``mesh`` file (any format trimesh
reads; path relative to the YAML file) is scaled by ``scale`` and re-centred on its bounding-box
centre, the point perception reports as the position.

``feature`` chooses the obstacle feature the reward sees: ``surface`` is the vector from the
nearest point of the geometry to the tool (so a clearance learned around a small object becomes a
clearance from the surface of a large one); ``radial`` keeps that length but points away from the
object's centre, like the paper's feature (so a flat face does not hold the tool head-on, see
:func:`wary.controller.geometry.features.radial_anchors`); ``centre`` is the paper's ``x - O``.

``collision_check: false`` leaves the class's objects out of the controller's safety check (the
FCL check of every planned horizon): they are objects the task is to touch, like a crumb that a
brush pushes along. Their reward term still applies.

``standoff`` (m, ``feature: centre`` or ``push``) centres the term that far *behind* the object
along the nominal path (the path frame's first axis, :mod:`wary.controller.problem.path_frame`): where a
tool that pushes the object forward along the path sits. An attracting class with a standoff brings
the tool to the object's back and then lets the nominal's progress push it, instead of pulling the
tool through it (which would make the tool chase an object it pushes ahead of itself).

``feature: push`` is ``centre`` with a standoff whose anchor is not a point but a segment across the
path, ``catch`` m to either side of the object's line: the feature is the vector from the segment's
nearest point to the tool (linearised once per control step at the previous plan). A tool within
``catch`` of the object's line is pulled only onto the line behind the object, not sideways: a
brush holds a crumb anywhere along its face, and an attraction that kept centring the tool on a
crumb that the brush drags sideways (friction) would chase it across the table.

``learned: true`` says the class's reward is whatever ``wary learn`` fits from demonstrations: the
file names the plugin (the form of the term) and no ``parameters``; the rest of it (geometry, margins,
feature, standoff, catch) is set from the shapes. A model learned with the class replaces its reward
(catalogue layer 4); without one, asking the class for its term is an error that names the file.
A task's objects that are learned this way carry no hand-set weight or covariance.

``instrument: true`` (``feature: centre``, 3-D tasks) evaluates a repelling term at the point of the
instrument nearest the object's centre (the shaft from the remote centre of motion to the tip), not at
the tip: for tall objects the shaft would pass through while the tip passes below. ``wary learn``
learns such a class with the same term. It is off by default: a demonstrator who keeps the tip away
from an object teaches a tip term, and the learned tip terms of the shipped 3-D example fit it better
(two of its held-out scenes at 0.43-0.56x the steering baseline's error with instrument terms, against
0.21-0.38x at the tip).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PositiveFloat, model_validator
from wary.controller.base.errors import InputError
from wary.controller.base.validation import is_file, read_yaml_mapping, resolve_relative, validate_model
from wary.obstacle_classes.registry import REGISTRY, Registry, RegistryError, looks_like_import_path


class Sphere(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    type: Literal["sphere"]
    radius: PositiveFloat


class Box(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    type: Literal["box"]
    size: tuple[PositiveFloat, PositiveFloat, PositiveFloat]


class Cylinder(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    type: Literal["cylinder"]
    radius: PositiveFloat
    length: PositiveFloat


class Capsule(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    type: Literal["capsule"]
    radius: PositiveFloat
    length: PositiveFloat


class Mesh(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    type: Literal["mesh"]
    file: str = Field(min_length=1)
    scale: PositiveFloat = 1.0


Geometry = Annotated[Sphere | Box | Cylinder | Capsule | Mesh, Field(discriminator="type")]


class ClassSpec(BaseModel):
    """One obstacle class: how the robot treats objects with this label."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(min_length=1)
    plugin: str = Field(min_length=1)
    parameters: dict = Field(default_factory=dict)
    geometry: Geometry | None = None
    safety_margin: float = Field(default=0.0, ge=0)
    feature: Literal["surface", "radial", "centre", "push"] = "surface"
    collision_check: bool = True
    standoff: float = Field(default=0.0, ge=0, le=0.5)
    catch: float = Field(default=0.0, ge=0, le=0.5)
    instrument: bool = False
    learned: bool = False

    @model_validator(mode="after")
    def _standoff_needs_centre(self) -> ClassSpec:
        if self.learned and self.parameters:
            raise ValueError("parameters: a class with learned: true holds no reward parameters (wary learn fits "
                             f"them); this one sets {', '.join(sorted(self.parameters))}")
        if self.instrument and self.feature != "centre":
            raise ValueError(f"instrument: only for feature centre (this class has feature {self.feature})")
        if self.standoff > 0 and self.feature not in ("centre", "push"):
            raise ValueError(f"standoff: only for feature centre or push (this class has feature {self.feature})")
        if self.catch > 0 and self.feature != "push":
            raise ValueError(f"catch: only for feature push (this class has feature {self.feature})")
        return self


@dataclass(frozen=True)
class ClassDefinition:
    """A validated class document with its plugin parameters and, for a mesh, the triangles.

    Parameters
    ----------
    spec: the class document. params: the plugin's validated parameters; None for a class whose reward is
        learned (``learned: true``), until a model's class replaces it.
    vertices: (V, 3) mesh vertices in the object frame (scaled, re-centred), m; None unless a mesh.
    faces: (F, 3) int64 triangle vertex indices; None unless a mesh.
    file: the YAML file it came from, if any.
    """

    spec: ClassSpec
    params: BaseModel | None
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None
    file: Path | None = None


def read_mesh(path: Path, scale: float, *, file: str | Path | None) -> tuple[np.ndarray, np.ndarray]:
    """Read a triangle mesh with trimesh; return vertices (V, 3) scaled and re-centred, m, and faces (F, 3)."""
    import trimesh  # heavy; only classes with meshes need it

    if not is_file(path, file=file, field="geometry.file"):
        raise InputError(f"mesh file not found: {path}", file=file, field="geometry.file")
    try:
        mesh = trimesh.load(str(path), force="mesh")
    except Exception as exc:
        raise InputError(f"cannot read mesh {path}: {exc}", file=file, field="geometry.file") from None
    faces = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), np.int64)
    if faces.ndim != 2 or faces.shape[0] == 0:
        raise InputError(f"mesh {path} has no triangles", file=file, field="geometry.file")
    vertices = np.asarray(mesh.vertices, float) * scale
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    return np.ascontiguousarray(vertices - 0.5 * (lo + hi)), np.ascontiguousarray(faces)


def parse_definition(
    data: dict, *, file: str | Path | None = None, registry: Registry = REGISTRY
) -> ClassDefinition:
    """Validate a class document, its plugin parameters and its mesh; errors name the file and the field.

    Parameters
    ----------
    data: the YAML mapping. file: where it came from (mesh paths are relative to its folder).
    registry: where plugin names are looked up.
    """
    plugin_name = data.get("plugin") if isinstance(data, dict) else None
    if isinstance(plugin_name, str) and looks_like_import_path(plugin_name):
        raise InputError(
            f"plugin must be a registered name, not an import path: {plugin_name!r}", file=file, field="plugin"
        )
    spec = validate_model(ClassSpec, data, file=file)
    try:
        plugin = registry.get(spec.plugin)
    except RegistryError as exc:
        raise InputError(str(exc), file=file, field="plugin") from None
    params = None if spec.learned else validate_model(plugin.Params, spec.parameters, file=file, prefix="parameters")
    vertices = faces = None
    if isinstance(spec.geometry, Mesh):
        base = Path(file).parent if file is not None else Path.cwd()
        path = resolve_relative(base, spec.geometry.file, file=file, field="geometry.file")
        vertices, faces = read_mesh(path, spec.geometry.scale, file=file)
        spec = spec.model_copy(update={"geometry": spec.geometry.model_copy(update={"file": str(path)})})
    return ClassDefinition(spec, params, vertices, faces, None if file is None else Path(file))


def parse_class(
    data: dict, *, file: str | Path | None = None, registry: Registry = REGISTRY
) -> tuple[ClassSpec, BaseModel]:
    """Validate a class document and its plugin parameters; errors name the file and the field."""
    d = parse_definition(data, file=file, registry=registry)
    return d.spec, d.params


def load_definition(path: str | Path, *, registry: Registry = REGISTRY) -> ClassDefinition:
    """Read and validate one class YAML file, with its mesh if it has one."""
    return parse_definition(read_yaml_mapping(path), file=path, registry=registry)


def load_class_file(path: str | Path, *, registry: Registry = REGISTRY) -> tuple[ClassSpec, BaseModel]:
    """Read and validate one class YAML file."""
    d = load_definition(path, registry=registry)
    return d.spec, d.params
