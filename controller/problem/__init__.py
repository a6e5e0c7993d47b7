"""The optimal-control problem as data and pure math: what the MPC solves and the IOC fits.

State ``s = [p, v]`` (2d,) with position p in m and velocity v in m/s; action ``a`` (d,) is the
acceleration in m/s^2; the model is the exact discretisation of a double integrator with step
``dt``.

* :mod:`.reward`       the reward's kernels (tracking term, Gaussian / keep-out / quadratic obstacle terms);
* :mod:`.limits`       hard limits (acceleration, velocity, workspace box);
* :mod:`.weights`      quadratic weights (tracking, velocity tracking, effort);
* :mod:`.obstacle_set` the obstacle terms of one solve, in the solver's arrays;
* :mod:`.path_frame`   the frame along the nominal path in which a class's covariance is learned;
* :mod:`.arrival`      the arrival fade of the obstacle terms, the distance a term keeps, the arrival test.
* :mod:`.shaft`        an obstacle term at the shaft's point nearest the obstacle (3-D), derivatives via the tip.

numpy (and numba kernels) in, numpy out. Imports :mod:`wary.controller.base` only.
"""
