"""Where a planar scene lies in the arm's base frame when neither the scene nor an option says.

``DEFAULT_PLANE_ORIGIN = (-0.05, -0.05, -0.15)`` m in ``PSM1_base``: 15 cm below the RCM, so that
the square ``[-0.05, 0.15]^2`` m of 2-D coordinates is comfortably inside the PSM's reach (see
:mod:`wary.controller.formats.plane`). Standard library only, so that the command line can show
it in its help without loading numpy.
"""

from __future__ import annotations

DEFAULT_PLANE_ORIGIN: tuple[float, float, float] = (-0.05, -0.05, -0.15)
