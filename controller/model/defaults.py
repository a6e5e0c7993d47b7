"""The MPC settings a model has when nothing says otherwise: ``wary learn``'s and ``skill.yaml``'s defaults.

:class:`wary.controller.learning.options.LearnOptions` learns with these, and
:class:`wary.controller.model.files.ControllerFile` reads a ``skill.yaml`` that leaves one out with
them. Standard library only, so that the command line can show them in its help without loading
numpy.
"""

from __future__ import annotations

DT = 0.02  # s, the MPC step
HORIZON = 30  # steps (0.6 s at DT)
MAX_ITER = 10  # iLQR iterations per control step
TOL = 1e-6  # iLQR convergence tolerance
