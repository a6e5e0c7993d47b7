"""The class catalogue: every obstacle class the controller knows, where each came from, and the
class used for labels it does not know.

Layers, each overriding the one before by class name:

1. built-in: the YAML files in ``obstacle_classes/builtin/`` (``marker``, ``cat``, ``chair``): the
   generic catalogue, for any task;
2. plugin: class documents a third-party plugin ships in its ``classes`` attribute;
3. supplied: the class folders a caller passes (``class_dirs``): a task's own classes, which only
   that task's learning and runs see (a task writes them into the models it learns, see
   :func:`wary.controller.learning.pipeline.supplied_class_keys`);
4. model: ``MODEL_DIR/obstacle_classes/*.yaml``, the classes ``wary learn`` wrote.

A plugin's, supplied or model class replaces the reward (plugin and parameters) of the class it
overrides; keys it leaves out (``geometry``, ``safety_margin``, ``feature``, ``collision_check``,
``standoff``, ``catch``) are inherited, so that a learned "cat" keeps the built-in cat's shape and
margin for the collision check.

The **default class** serves unknown labels (docs/safety.md, "Unknown labels": the most conservative
configured class). A model may name it in ``skill.yaml`` (key ``default_class``); otherwise it is
the repulsive class with the largest ``reach + safety_margin``, where ``reach`` is the distance
over which the class's term pushes the tool away (Gaussian: ``sqrt(lambda_max(R))``, the 1/e
width along its widest axis; keep-out: its margin); ties go to the larger geometry, then to the
name. A label that falls back is logged as a warning, once per label.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydantic import BaseModel
from wary.controller.base.errors import InputError
from wary.controller.base.validation import read_yaml_mapping
from wary.controller.geometry.shapes import Shape, embed
from wary.obstacle_classes.plugin import ObstacleClassPlugin, Term
from wary.obstacle_classes.registry import REGISTRY, Registry
from wary.obstacle_classes.schema import (
    Box,
    Capsule,
    ClassDefinition,
    ClassSpec,
    Cylinder,
    Mesh,
    Sphere,
    load_definition,
    parse_definition,
)

log = logging.getLogger(__name__)

BUILTIN_DIR = Path(__file__).resolve().parent / "builtin"
INHERITED_KEYS = ("geometry", "safety_margin", "feature", "collision_check", "standoff", "catch", "instrument")


@dataclass(frozen=True)
class ClassEntry:
    """One class in the catalogue.

    Parameters
    ----------
    definition: the validated class document (with mesh triangles if any).
    plugin: the reward plugin it names.
    origin: "built-in", "plugin", "supplied" or "model".
    source: the file (or plugin) it was read from.
    plugin_origin: where the plugin came from (see :meth:`Registry.origin`).
    overrides: the origin and source of the entry it replaced, if any.
    provenance: for each key of :data:`INHERITED_KEYS`, ``"<origin> (<source>)"`` of the layer that
        set it (this entry's own, or the one it inherited it from), or ``"default"`` when no layer did.
    """

    definition: ClassDefinition
    plugin: ObstacleClassPlugin
    origin: str
    source: str
    plugin_origin: str
    overrides: str | None = None
    provenance: dict[str, str] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.definition.spec.name

    @property
    def spec(self) -> ClassSpec:
        return self.definition.spec

    @property
    def params(self) -> BaseModel | None:
        """The plugin's parameters; None for a class whose reward is learned and not yet supplied by a model."""
        return self.definition.params

    def term(self, dim: int) -> Term:
        """The class's reward term for a ``dim``-dimensional model."""
        if self.params is None:
            raise InputError(f"class {self.name!r} has no reward yet (learned: true): run with a model that "
                             "wary learn wrote with this class", file=self.source, field="learned")
        return self.plugin.term(self.params, dim)

    @property
    def reach(self) -> float:
        """Distance (m) over which the term repels (0: never, or unknown); see the module doc."""
        return 0.0 if self.params is None else float(self.plugin.reach(self.params))

    def shape(self, position: np.ndarray, size: np.ndarray | None = None, rotation: np.ndarray | None = None) -> Shape:
        """The geometry of one object of this class centred at ``position`` (d,), m.

        ``size`` (3,) is a detected bounding box (full extents in the object's axes, m): it becomes
        the object's box when the class has no geometry or a box geometry; other shapes keep the
        class's own dimensions. ``rotation`` (3, 3): the object's axes in the base frame (a
        detection's ``bbox.center.orientation``, a scene's ``orientation``); the class geometry is
        placed in them. None: the base frame's axes.
        """
        centre = embed(np.asarray(position, float))
        g = self.spec.geometry
        if size is not None and (g is None or isinstance(g, Box)):
            return Shape("box", centre, 0.5 * np.asarray(size, float), rotation=rotation)
        if g is None:
            return Shape.point(centre)
        if isinstance(g, Sphere):
            return Shape("sphere", centre, [g.radius, 0.0, 0.0])
        if isinstance(g, Box):
            return Shape("box", centre, 0.5 * np.asarray(g.size, float), rotation=rotation)
        if isinstance(g, Cylinder | Capsule):
            return Shape(g.type, centre, [g.radius, 0.5 * g.length, 0.0], rotation=rotation)
        assert isinstance(g, Mesh)
        return Shape("mesh", centre, vertices=self.definition.vertices, faces=self.definition.faces, rotation=rotation)

    def conservativeness(self) -> tuple[float, float]:
        """The default-class rule's measure: (reach + safety margin, or -inf if it never repels; geometry size), m."""
        repel = self.reach
        size = self.shape(np.zeros(3)).bounding_radius
        return (repel + self.spec.safety_margin if repel > 0 else -np.inf, size)


@dataclass
class ClassCatalogue:
    """Classes by name, with the default class for unknown labels.

    Parameters
    ----------
    entries: class name -> entry.
    default_name: the class used for unknown labels.
    default_reason: why it is the default ("skill.yaml default_class" or the rule).
    """

    entries: dict[str, ClassEntry]
    default_name: str
    default_reason: str
    _warned: set[str] = field(default_factory=set, repr=False)

    def __contains__(self, name: str) -> bool:
        return name in self.entries

    def __getitem__(self, name: str) -> ClassEntry:
        return self.entries[name]

    def names(self) -> list[str]:
        return sorted(self.entries)

    @property
    def default(self) -> ClassEntry:
        return self.entries[self.default_name]

    def resolve(self, label: str) -> ClassEntry:
        """The class for a perceived label: its own entry, else the default class (warned once per label)."""
        entry = self.entries.get(label)
        if entry is not None:
            return entry
        if label not in self._warned:
            self._warned.add(label)
            log.warning(
                "unknown obstacle class %r: treating it as the default class %r (%s)",
                label, self.default_name, self.default_reason,
            )
        return self.default


def _entry(
    definition: ClassDefinition, origin: str, source: str, registry: Registry, previous: ClassEntry | None
) -> ClassEntry:
    given = definition.spec.model_fields_set
    here = f"{origin} ({source})"
    provenance = {k: here if k in given else "default" for k in INHERITED_KEYS}
    if previous is not None and origin != "built-in":
        provenance.update({k: previous.provenance.get(k, "default") for k in INHERITED_KEYS if k not in given})
        inherit = {k: getattr(previous.spec, k) for k in INHERITED_KEYS if k not in given}
        if inherit:
            spec = definition.spec.model_copy(update=inherit)
            mesh = "geometry" in inherit
            definition = ClassDefinition(
                spec,
                definition.params,
                previous.definition.vertices if mesh else definition.vertices,
                previous.definition.faces if mesh else definition.faces,
                definition.file,
            )
    name = definition.spec.plugin
    return ClassEntry(
        definition,
        registry.get(name),
        origin,
        source,
        registry.origin(name),
        None if previous is None else f"{previous.origin} ({previous.source})",
        provenance,
    )


def read_class_dir(folder: Path, registry: Registry) -> list[ClassDefinition]:
    """Every ``*.yaml`` class file in ``folder``, sorted by file name; names must match file names."""
    out: list[ClassDefinition] = []
    seen: dict[str, Path] = {}
    for path in sorted(folder.glob("*.yaml")):
        d = load_definition(path, registry=registry)
        if d.spec.name != path.stem:
            raise InputError(f"class name {d.spec.name!r} does not match the file name {path.name!r}",
                             file=path, field="name")
        if d.spec.name in seen:
            raise InputError(f"class {d.spec.name!r} is also defined in {seen[d.spec.name]}", file=path, field="name")
        seen[d.spec.name] = path
        out.append(d)
    return out


def load_catalogue(
    model_dir: str | Path | None = None,
    *,
    registry: Registry = REGISTRY,
    builtin_dir: str | Path | None = BUILTIN_DIR,
    class_dirs: Sequence[str | Path] = (),
) -> ClassCatalogue:
    """Built-in classes, then classes shipped by plugins, then supplied folders' classes, then a model's
    classes (each overriding by name).

    Parameters
    ----------
    model_dir: a model directory (reads ``obstacle_classes/*.yaml`` and ``skill.yaml``'s
        ``default_class``), or None.
    registry: where plugin names are looked up.
    builtin_dir: the built-in class folder (None: no built-ins).
    class_dirs: further class folders, in order (a task's own classes; see the module docstring).
    """
    entries: dict[str, ClassEntry] = {}
    if builtin_dir is not None:
        for d in read_class_dir(Path(builtin_dir), registry):
            entries[d.spec.name] = _entry(d, "built-in", str(d.file), registry, None)
    for plugin_name in registry.names():
        plugin = registry.get(plugin_name)
        for i, doc in enumerate(getattr(plugin, "classes", ()) or ()):
            where = f"plugin {plugin_name!r} classes[{i}]"
            d = parse_definition(dict(doc), file=where, registry=registry)
            entries[d.spec.name] = _entry(d, "plugin", where, registry, entries.get(d.spec.name))
    for folder in class_dirs:
        for d in read_class_dir(Path(folder), registry):
            entries[d.spec.name] = _entry(d, "supplied", str(d.file), registry, entries.get(d.spec.name))
    default_name = None
    default_reason = ""
    if model_dir is not None:
        model_dir = Path(model_dir)
        if not model_dir.is_dir():
            raise InputError("model directory not found", file=model_dir)
        folder = model_dir / "obstacle_classes"
        if folder.is_dir():
            for d in read_class_dir(folder, registry):
                entries[d.spec.name] = _entry(d, "model", str(d.file), registry, entries.get(d.spec.name))
        skill = model_dir / "skill.yaml"
        if skill.is_file():
            value = read_yaml_mapping(skill).get("default_class")
            if value is not None:
                if not isinstance(value, str) or value not in entries:
                    known = ", ".join(sorted(entries))
                    raise InputError(f"default_class {value!r} is not a known class; known: {known}",
                                     file=skill, field="default_class")
                default_name, default_reason = value, f"default_class in {skill}"
    if not entries:
        raise InputError("no obstacle classes are configured (no built-ins, plugins or model classes)")
    if default_name is None:
        ranked = sorted(entries.values(), key=lambda e: (*(-v for v in e.conservativeness()), e.name))
        default_name = ranked[0].name
        default_reason = "the most conservative class: largest reach + safety margin"
    return ClassCatalogue(entries, default_name, default_reason)
