"""End-to-end tasks that drive the simulator and the controller as processes over the wire.

* :mod:`.demo`  ``wary demo``: learn, simulate and control the cat/chair scene;
* every other task is a sub-package holding all of its parts: its scene section, simulator rig,
  obstacle classes and ``wary`` command, which the generic code finds by name through registries
  (:mod:`wary.controller.base.registry`), filled from the entry points in ``pyproject.toml``. No
  module outside a task's package names it; adding a task edits no generic module.

The top of the library: may import every layer below, never the command line.
"""
