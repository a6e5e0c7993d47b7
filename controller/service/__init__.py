"""The controller service (``wary run``): the learned MPC as a long-running Zenoh node.

Pure parts first, the network at the edge:

* :mod:`.settings`   the service's options (validated, ``extra="forbid"``);
* :mod:`.frames`     the task frame: a planar model's plane in ``PSM1_base``;
* :mod:`.trajectory` double-integrator plans evaluated between model steps, warm starts,
  fractional reference windows;
* :mod:`.estimator`  the state estimate (measured position, servo-lag compensated, filtered);
* :mod:`.lag`        the servo lag measured online: the delay that best explains the measurements;
* :mod:`.limiter`    the last clamp of every setpoint (velocity, acceleration, workspace);
* :mod:`.perception` detections -> obstacles by class (move without rebuild, orient on the nominal);
* :mod:`.inputs`     the input records (pose, arm state, detections, goal, clock jump) and the arm check;
* :mod:`.goals`      the checks a new goal passes, its nominal duration;
* :mod:`.motion`     what is in progress: the goal being planned, the motion, the setpoint stream;
* :mod:`.states`     the states (a ``str`` enum: idle, moving, holding, stopped, fault) and transitions;
* :mod:`.pipeline`   the per-tick pipeline of a motion: estimate, solve, check, emit;
* :mod:`.model_swap` what a tick builds from a model; a model offered while running, until installed;
* :mod:`.status`     the controller's part of the ``controller/status`` JSON document;
* :mod:`.control`    :class:`~.control.Controller`: inputs + time -> setpoint (pure, clock-free);
* :mod:`.planner`    nominal rollouts for new goals, inline or on a worker thread;
* :mod:`.figures`    loop figures (rate, latency, gaps, deadline misses) in fixed-bin histograms;
* :mod:`.freshness`  per input stream: duplicates, out-of-order samples, clock jumps (stamps);
* :mod:`.inbox`      latest-sample holders the Zenoh callbacks write, through the stamp filters;
* :mod:`.model_watch` the model directory while running: changed (staged for the next goal) or gone;
* :mod:`.node`       the Zenoh node: subscribers, the paced loop, ``servo_cp`` and ``controller/status``;
* :mod:`.compile_watch` numba compilations after the warm-up (``compiles`` in the status);
* :mod:`.realtime`   opt-in SCHED_FIFO for the loop thread (``wary run --realtime``);
* :mod:`.status_text` one line of text for a status document (``wary status``, ``wary goal``).

No module here imports the simulator, the IOC or the learning pipeline (import-linter contracts in
``pyproject.toml``): the service reaches any arm through the wire contract and reads a model with
:mod:`wary.controller.model`. Clients of a running service live in :mod:`wary.controller.client`.
"""
