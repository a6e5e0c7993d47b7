"""Perceived obstacles as reward terms: class lookup in the catalogue, shape, per-step features.

* :mod:`.terms` :class:`~.terms.HorizonObstacles`: scene obstacles + class catalogue -> the solver's
  :class:`~wary.controller.problem.obstacle_set.ObstacleSet` each control step, and the FCL check.
* :mod:`.claims` which obstacles claim a goal: inside a keep-out (refused) or within a reach (said).
* :mod:`.culling` which obstacles can reach the next horizon, and the K nearest along the plan.

Sits above :mod:`wary.obstacle_classes` (it resolves labels in a catalogue) and below the MPC's
users; imports the base, problem and geometry layers and ``wary.obstacle_classes``.
"""
