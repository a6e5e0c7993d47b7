"""The sweeping task (``wary sweep``): push every crumb into the dust pan, never touch the vase.

Everything the task adds lives here; generic code finds its parts through registries, by name
(the entry points in pyproject.toml), and never imports this package:

* :mod:`.scene`         the ``sweep:`` scene section (entry point ``wary.scene_sections``);
* :mod:`.sim`           the simulator rig: layout, PyBullet bodies, Zenoh keys (``wary.sim_rigs``);
* :mod:`.command`       ``wary sweep`` (``wary.commands``);
* :mod:`.classes`       the task's obstacle classes ``crumb`` and ``vase`` (``obstacle_classes/*.yaml``);
* :mod:`.wire`          the simulator's sweep keys and their JSON messages;
* :mod:`.model`         the model learned (with the task's classes) and cached;
* :mod:`.trials`        placements near the demonstrated ones, scoring, the summary (pure);
* :mod:`.client`        the orchestrator's Zenoh peer (the controller client plus the sweep keys);
* :mod:`.runner`        learn, start the simulator and the controller, run the trials;
* :mod:`.pool`          the trials shared among ``--jobs`` simulator + controller pairs;
* :mod:`.figure`        the top view of one trial;
* :mod:`.demonstrator`  the stroke and the responses of the demonstrations' demonstrator.
"""
