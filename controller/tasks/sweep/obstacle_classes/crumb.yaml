# Object A of the sweeping task: a crumb (a 10 x 10 x 8 mm plastic block) that the brush pushes into the
# dust pan. An attracting term (negative weight) on the line just behind it (standoff, catch) brings
# the brush to its back, and the nominal's progress pushes it on. A class of the task, not a built-in
# (controller/tasks/sweep/classes.py): the task learns with it, and its model's learned "crumb"
# replaces the reward and carries this geometry, standoff, catch and collision_check. The robot is
# meant to touch it, so the controller's safety check leaves it out.
name: crumb
plugin: gaussian
parameters:
  weight: -24.0            # what wary learn finds from examples/sweep/demos
  covariance: [[0.00078, 0.0, 0.0], [0.0, 0.00078, 0.0], [0.0, 0.0, 0.00078]]   # (28 mm)^2
  frame: path
geometry:
  type: box
  size: [0.010, 0.010, 0.008]   # m
safety_margin: 0.0
feature: push
standoff: 0.013            # m: where it sits in the middle of the V-faced brush, from the shapes: scene.push_standoff (5 + 5 tan 30° + 5 mm)
catch: 0.004               # m: the V face keeps it in the middle; within 4 mm of the line it is not pulled sideways
collision_check: false
