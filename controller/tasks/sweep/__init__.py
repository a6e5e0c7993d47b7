"""The sweeping task (``wary sweep``): push every crumb into the dust pan, never touch the vase.

* :mod:`.trials`  placements near the demonstrated ones, scoring, the summary (pure);
* :mod:`.client`  the orchestrator's Zenoh peer (the controller client plus the simulator's sweep keys);
* :mod:`.runner`  learn, start the simulator and the controller, run the trials;
* :mod:`.figure`  the top view of one trial.

The scene format is :mod:`wary.controller.tasks.sweep.scene`; the simulator's side is ``wary.sim.sweep``.
"""
