"""Scene sections: a task's own top-level key in a scene YAML, validated by the model registered for it.

A scene (:mod:`wary.controller.formats.scene`) has its own keys (``start``, ``goal``, ``obstacles``,
...). Any other top-level key must name a registered :class:`SceneSection`, whose pydantic model
validates the key's value (errors name the field inside it, e.g. ``mytask.size``); a key that names
no section is an "unknown key" error, exactly like a misspelt one. A section's ``check`` sees the
whole validated scene (e.g. a task that is only planar) and raises ``ValueError`` to refuse it.

Sections come from installed distributions through the entry-point group ``wary.scene_sections``
(the entry point's name is the section's name and the YAML key)::

    [project.entry-points."wary.scene_sections"]
    mytask = "my_pkg.scene:SECTION"

or from :func:`register_section` (a script, a test). Two sections of one name are an error, and so is
a section named like one of the scene's own keys.

Why a registry rather than a field per task: the scene stays the one type that every command reads
(``wary plan``, ``wary sim``, ``wary record``), and a new task adds its key without editing it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from pydantic import BaseModel
from wary.controller.base.registry import Registry, RegistryError

ENTRY_POINT_GROUP = "wary.scene_sections"


@dataclass(frozen=True)
class SceneSection:
    """The top-level scene key ``name``, validated by ``model``.

    Parameters
    ----------
    name: the YAML key (a plain word, not one of the scene's own keys).
    model: the pydantic model of its value (``extra="forbid"``, so that misspelt keys are errors).
    check: ``check(scene, value)`` raises ``ValueError`` (its message says why) if the rest of the
        scene does not suit the section; called after the scene's own keys are valid.
    """

    name: str
    model: type[BaseModel]
    check: Callable[[BaseModel, BaseModel], None] | None = None  # (the Scene, the section's value)


#: The scene's own keys and attributes, which no section may take (:mod:`wary.controller.formats.scene`
#: fills it; this module does not import the scene, which imports it).
SCENE_KEYS: set[str] = set()


def _not_a_scene_key(section: SceneSection) -> None:
    if not (isinstance(section.model, type) and issubclass(section.model, BaseModel)):
        raise RegistryError(f"scene section {section.name!r}: model must be a pydantic model class")
    if section.name in SCENE_KEYS:
        raise RegistryError(f"scene section {section.name!r}: a scene's own key cannot be a section")


#: The process-wide registry the scene validator reads.
SECTIONS: Registry[SceneSection] = Registry(ENTRY_POINT_GROUP, "scene section", check=_not_a_scene_key)


def register_section(section: SceneSection) -> SceneSection:
    """Register a section in :data:`SECTIONS` (duplicates are an error); returns it."""
    return SECTIONS.register(section)
