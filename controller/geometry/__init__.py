"""Geometry of obstacles and the tool: shapes and exact nearest points, clearance bounds, FCL.

* :mod:`.shapes`    obstacle shapes (sphere, box, cylinder, capsule, mesh) and closed-form nearest points;
* :mod:`.clearance` certified lower bounds on tool-to-obstacle distances (numba);
* :mod:`.collision` the FCL collision world of a planned horizon (tool tip and shaft);
* :mod:`.features`  shape-aware obstacle features: nearest points for a horizon, FCL for meshes;
* :mod:`.surface_anchors` the same features' anchors for every primitive of a horizon in one compiled pass.

numpy, numba and FCL; no files, no network. Imports :mod:`wary.controller.base` only.
"""
