"""The sweeping task's stroke and the demonstrator's responses to its objects (``examples/sweep/generate.py``).

The seeded human-like demonstrator is :mod:`wary.sim.demonstrator`; this is what it does in the
sweeping task: the board (the brush's stroke from P_I to the dust pan) and how it reacts to a
crumb (brings the brush onto it) and a vase (keeps away). Positions m.
"""

from __future__ import annotations

import numpy as np
from wary.controller.tasks.sweep.scene import CRUMB, VASE
from wary.sim.demonstrator import Board, Response


def sweep_board() -> Board:
    """The sweeping task: from P_I at the plane origin to the dust pan 14 cm along +x (a slightly bowed stroke).

    The tool goal (0.142, 0) m puts the brush's front face 17 mm past the pan's mouth at x = 0.13 m, so
    that a crumb pushed ahead of it ends well inside the pan. There are no walls (``half_width`` is
    only used to draw them).
    """
    control = np.array([[0.0, 0.0], [0.05, 0.008], [0.09, 0.0], [0.142, 0.0]])
    return Board(control, half_width=0.06)


def sweep_responses() -> dict[str, Response]:
    """Bring the brush onto a crumb (object A, attract) and keep it 4 cm from a vase's centre (object B).

    The person moves the brush only until the crumb is 5 mm from its middle (well inside the 3 cm
    brush), not all the way onto the crumb's line: a crumb already in the brush's swath needs no swerve.

    4 cm from the vase's axis keeps the 3 cm brush's farthest corner (20 mm from the tip) about
    1 cm from the vase's surface (radius 1 cm); the swerve starts about 5 cm ahead of it.
    """
    return {CRUMB: Response(clearance=0.0, reach=0.03, attract=True),
            VASE: Response(clearance=0.040, reach=0.05)}
