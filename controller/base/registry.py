"""Registries of named extensions, filled by a decorator and by an entry-point group; names are unique.

The pattern of :mod:`wary.obstacle_classes.registry`, for the places where a task plugs into generic
code without the generic code naming it: scene sections (:mod:`wary.controller.formats.sections`),
simulator rigs (:mod:`wary.sim.rigs`) and ``wary`` sub-commands (:mod:`wary.controller.cli`).

An installed distribution advertises its extension in its ``pyproject.toml``::

    [project.entry-points."wary.scene_sections"]
    mytask = "my_pkg.scene:SECTION"

The entry point's name must equal the object's ``name``. Entry points are imported lazily, on the
first look-up (or the first registration), so that a broken extension only fails what needs it.
A script or a test registers an object with :meth:`Registry.register` instead. A name registered
twice, by whatever route, is an error: nothing overrides anything silently.
"""

from __future__ import annotations

import importlib.metadata
import logging
import re
import types
from collections.abc import Callable
from typing import Generic, TypeVar

from wary.controller.base.errors import WaryError

log = logging.getLogger(__name__)

T = TypeVar("T")

# A plain identifier-like word: anything with dots, colons or slashes would read as an import path.
NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_\-]*$")


class RegistryError(WaryError, ValueError):
    """A duplicate name, an unknown name, or a broken entry point."""


class Registry(Generic[T]):
    """Objects with a ``name`` attribute, keyed by it.

    Parameters
    ----------
    group: the entry-point group installed distributions advertise their objects in.
    what: what an object is, for messages ("scene section").
    check: called with every object before it is added; raises :class:`RegistryError` to refuse it.
    """

    def __init__(self, group: str, what: str, *, check: Callable[[T], None] | None = None) -> None:
        self.group = group
        self.what = what
        self._check = check
        self._objects: dict[str, T] = {}
        self._origin: dict[str, str] = {}
        self._entry_points_loaded = False

    def add(self, obj: T, origin: str = "") -> T:
        """Register ``obj`` under ``obj.name``; a name already taken is a :class:`RegistryError`."""
        self.load_entry_points()  # so that reusing an installed name is a duplicate, never an override
        name = getattr(obj, "name", None)
        if not isinstance(name, str) or not NAME.match(name):
            raise RegistryError(f"{self.what} {obj!r}: its name must be a plain word (letters, digits, _ or -), "
                                f"got {name!r}")
        if name in self._objects:
            raise RegistryError(f"duplicate {self.what} {name!r}: {origin or _where(obj)} and {self._origin[name]}")
        if self._check is not None:
            self._check(obj)
        self._objects[name] = obj
        self._origin[name] = origin or f"registered ({_where(obj)})"
        return obj

    def register(self, obj: T) -> T:
        """Decorator (or call): register ``obj`` in this registry; returns it unchanged."""
        return self.add(obj, f"registered ({_where(obj)})")

    def remove(self, name: str) -> None:
        """Forget ``name`` (a test's temporary registration); unknown names are ignored."""
        self._objects.pop(name, None)
        self._origin.pop(name, None)

    def load_entry_points(self) -> None:
        """Import and register every object advertised in the entry-point group (once)."""
        if self._entry_points_loaded:
            return
        self._entry_points_loaded = True
        for ep in importlib.metadata.entry_points(group=self.group):
            dist = ep.dist.name if ep.dist is not None else "unknown distribution"
            try:
                obj = ep.load()
            except Exception as exc:
                raise RegistryError(f"entry point {ep.name!r} ({dist}: {ep.value}) failed to load: {exc}") from exc
            if getattr(obj, "name", None) != ep.name:
                raise RegistryError(f"entry point {ep.name!r} ({dist}: {ep.value}) names a {self.what} called "
                                    f"{getattr(obj, 'name', None)!r}; the two names must agree")
            self.add(obj, f"entry point ({dist}: {ep.value})")
            log.debug("registered %s %r from %s", self.what, ep.name, dist)

    def find(self, name: str) -> T | None:
        """The object registered as ``name``, or None."""
        self.load_entry_points()
        return self._objects.get(name)

    def get(self, name: str) -> T:
        """The object registered as ``name``, or a :class:`RegistryError` listing the known names."""
        obj = self.find(name)
        if obj is None:
            known = ", ".join(sorted(self._objects)) or "none"
            raise RegistryError(f"unknown {self.what} {name!r}; registered: {known}")
        return obj

    def origin(self, name: str) -> str:
        """Where ``name`` came from: ``registered (module)`` or ``entry point (distribution: target)``."""
        self.get(name)
        return self._origin[name]

    def names(self) -> list[str]:
        self.load_entry_points()
        return sorted(self._objects)

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and self.find(name) is not None


def _where(obj: object) -> str:
    if isinstance(obj, types.ModuleType):
        return obj.__name__
    module = getattr(obj, "__module__", None) or type(obj).__module__
    return f"{module}.{getattr(obj, 'name', '?')}"
