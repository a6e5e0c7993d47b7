"""The sweeping task's simulator rig (:mod:`wary.sim.rigs`), registered for scenes with a ``sweep:`` section.

* :mod:`.layout` the brush, the dust pan and the loose objects in ``PSM1_base`` (pure numpy);
* :mod:`.rig`    their bodies and physics in the PyBullet world, the touch counters and the report;
* :mod:`.node`   the simulator's ``<arm>/sim/objects`` and ``<arm>/sim/place_objects``;
* :mod:`.replay` a demonstration's tool path played in that world, the objects' motion recorded.

:data:`RIG` is the entry point ``sweep`` of the group ``wary.sim_rigs`` (pyproject.toml): wary.sim
finds it by the scene section's name and never imports this package.
"""

from __future__ import annotations

from wary.controller.tasks.sweep.scene import SWEEP
from wary.controller.tasks.sweep.sim.layout import sweep_layout
from wary.controller.tasks.sweep.sim.node import SweepNode
from wary.controller.tasks.sweep.sim.rig import SweepRig
from wary.controller.tasks.sweep.wire import SIM_PLACE_OBJECTS
from wary.sim.rigs import SimRig

RIG = SimRig(SWEEP, layout=sweep_layout, world=SweepRig, node=SweepNode, input_topics=(SIM_PLACE_OBJECTS,))
