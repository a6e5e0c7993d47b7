"""Reaching a running controller and arm from outside, and starting wary processes.

* :mod:`.controller` :class:`~.controller.ControllerClient`: a plain Zenoh client of the controller
  and the arm (operator commands, tasks, tests, benchmarks);
* :mod:`.recorder`   :func:`~.recorder.record_demonstration`: an arm's ``measured_cp`` and the
  obstacles into a demonstration (``wary record``);
* :mod:`.processes`  ``wary <command>`` as a child process group, always cleaned up;
* :mod:`.starvation` what the simulator's ``sim/status`` says about its having been starved of CPU;
* :mod:`.priority`   a watcher (``wary demo``, ``wary view``) lowering its threads below what it watches.

Speaks only the wire contract; imports :mod:`wary.controller.wire`, the data formats (the recorder
writes demonstrations) and the base layer.
"""
