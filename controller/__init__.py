"""The brain of wary, installed as ``wary.controller``: one sub-package per concept.

From the bottom of the stack up (a package imports only packages below it; import-linter checks
this in ``make lint``, contracts in ``pyproject.toml``):

* :mod:`.base`      errors, ``check_*`` array checks, YAML validation, atomic files;
* :mod:`.problem`   the optimal-control problem as data: reward kernels, limits, weights, path frames;
* :mod:`.geometry`  obstacle shapes, clearance bounds, the FCL collision world, shape-aware features;
* :mod:`.wire`      the wire contract: Zenoh keys, CDR codec, sessions, TLS certificates;
* :mod:`.formats`   scenes, planar frames, demonstrations, recordings;
* :mod:`.skill`     the nominal skill: NLPCA, DMP, DS-GMR, the steering baseline, path metrics;
* ``wary.obstacle_classes`` (its own top-level package) sits here: class plugins, schema, catalogue;
* :mod:`.obstacles` perceived obstacles -> the solver's obstacle terms and the FCL check;
* :mod:`.model`     a learned model's types and its directory on disk;
* :mod:`.mpc`       the receding-horizon solvers (compiled iLQR, the L-BFGS reference), the closed loop;
* :mod:`.ioc`       inverse optimal control: the loss, its parameters, the fit;
* :mod:`.planning`  ``wary plan``: the closed loop on a scene, the reward field and its figure;
* :mod:`.learning`  ``wary learn``: demonstrations -> model, and the cached model of shipped demos;
* :mod:`.client`    reaching a running controller and arm from outside; wary child processes;
* :mod:`.service`   ``wary run``: the controller as a long-running Zenoh node (never imports the IOC);
* ``wary.sim`` (its own top-level package) sits beside the service and never imports it;
* :mod:`.tasks`     end-to-end tasks over the wire: ``wary demo`` and one sub-package per task;
* :mod:`.commands`  one module per ``wary`` sub-command, thin layers over the library.

One module sits at the top: :mod:`.cli`, the ``wary`` console script's entry point
(``wary = "wary.controller.cli:main"`` in ``pyproject.toml``, and ``python -m wary``). Scripts,
systemd units and users' wrappers start it by that name, so it stays where it is; it only builds
the parser from :mod:`.commands` and the tasks' registered commands, and turns user errors into exit
status 2.
"""
