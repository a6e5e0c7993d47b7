"""The plugin registry: filled by the :func:`register` decorator and by the entry-point group
``wary.obstacle_classes``. Names are unique; YAML refers to plugins by name, never by import path.

A third-party distribution advertises its plugin class in its ``pyproject.toml``::

    [project.entry-points."wary.obstacle_classes"]
    inverse_square = "my_lab_plugins:InverseSquarePlugin"

The entry point's name must equal the plugin's ``name``. The registry imports entry points lazily,
on the first look-up, so that ``wary --help`` stays fast and a broken plugin only fails the
commands that need plugins.
"""

from __future__ import annotations

import importlib.metadata
import logging
import re
from typing import TYPE_CHECKING

from wary.controller.base.errors import WaryError

if TYPE_CHECKING:
    from wary.obstacle_classes.plugin import ObstacleClassPlugin

log = logging.getLogger(__name__)

ENTRY_POINT_GROUP = "wary.obstacle_classes"

# A plugin name is a plain identifier-like word: anything with dots, colons or slashes would read
# as an import path or a file, which YAML must never contain.
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_\-]*$")


class RegistryError(WaryError, ValueError):
    """A duplicate plugin name, an unknown name, or a broken entry point."""


def looks_like_import_path(name: str) -> bool:
    """True if ``name`` contains a dot, colon or slash (``pkg.mod:Class``, ``a/b.py``)."""
    return any(c in name for c in ".:/\\")


class Registry:
    """Reward plugins keyed by name; ``origin(name)`` records where each came from.

    Parameters
    ----------
    group: the entry-point group to read third-party plugins from.
    builtins: register the built-in plugins (``gaussian``, ``keepout``) of :mod:`.plugin`.
    """

    def __init__(self, group: str = ENTRY_POINT_GROUP, *, builtins: bool = True) -> None:
        self.group = group
        self._plugins: dict[str, ObstacleClassPlugin] = {}
        self._origin: dict[str, str] = {}
        self._entry_points_loaded = False
        self._builtins = builtins
        self._builtins_loaded = False

    def add(self, plugin_cls: type, origin: str = "built-in") -> type:
        """Register ``plugin_cls`` (a subclass of :class:`~.plugin.ObstacleClassPlugin`) under its name."""
        from wary.obstacle_classes.plugin import ObstacleClassPlugin

        self._load_builtins()  # so that a plugin reusing a built-in name is a duplicate, never a silent override
        if not (isinstance(plugin_cls, type) and issubclass(plugin_cls, ObstacleClassPlugin)):
            raise RegistryError(f"{plugin_cls!r} is not a subclass of ObstacleClassPlugin")
        name = getattr(plugin_cls, "name", None)
        if not isinstance(name, str) or not name:
            raise RegistryError(f"plugin {plugin_cls.__qualname__} has no name")
        if not _NAME.match(name):
            raise RegistryError(f"plugin name {name!r} must be a plain word (letters, digits, _ or -), not a path")
        params = getattr(plugin_cls, "Params", None)
        from pydantic import BaseModel

        if not (isinstance(params, type) and issubclass(params, BaseModel)):
            raise RegistryError(f"plugin {name!r}: Params must be a pydantic model class")
        if name in self._plugins:
            raise RegistryError(
                f"duplicate obstacle-class plugin {name!r}: {plugin_cls.__module__}.{plugin_cls.__qualname__}"
                f" and {self._origin[name]}"
            )
        self._plugins[name] = plugin_cls()
        self._origin[name] = origin if origin != "built-in" else f"built-in ({plugin_cls.__module__})"
        return plugin_cls

    def _load_builtins(self) -> None:
        if self._builtins_loaded or not self._builtins:
            return
        self._builtins_loaded = True
        from wary.obstacle_classes.plugin import BUILTIN_PLUGINS

        for cls in BUILTIN_PLUGINS:
            self.add(cls)

    def load_entry_points(self) -> None:
        """Import and register every plugin advertised in the entry-point group (once)."""
        self._load_builtins()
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
                raise RegistryError(
                    f"entry point {ep.name!r} ({dist}: {ep.value}) names a plugin called "
                    f"{getattr(obj, 'name', None)!r}; the two names must agree"
                )
            self.add(obj, origin=f"plugin ({dist}: {ep.value})")
            log.debug("registered obstacle-class plugin %r from %s", ep.name, dist)

    def get(self, name: str) -> ObstacleClassPlugin:
        """The plugin registered as ``name``, or a :class:`RegistryError` listing the known names."""
        self.load_entry_points()
        try:
            return self._plugins[name]
        except KeyError:
            known = ", ".join(sorted(self._plugins))
            raise RegistryError(f"unknown obstacle-class plugin {name!r}; registered: {known}") from None

    def origin(self, name: str) -> str:
        """Where plugin ``name`` came from: ``built-in (module)`` or ``plugin (distribution: target)``."""
        self.get(name)
        return self._origin[name]

    def names(self) -> list[str]:
        self.load_entry_points()
        return sorted(self._plugins)

    def __contains__(self, name: str) -> bool:
        self.load_entry_points()
        return name in self._plugins


REGISTRY = Registry()


def register(plugin_cls: type) -> type:
    """Class decorator: register a plugin in the process-wide :data:`REGISTRY` (duplicates are an error).

    For plugins defined in a script or a test; an installed distribution should use an entry point
    instead, so that ``wary`` finds it without importing the module first.
    """
    return REGISTRY.add(plugin_cls, origin=f"registered ({plugin_cls.__module__})")
