# Object B of the sweeping task: a vase (2 cm across, 3 cm tall) that nothing may touch. The safety
# margin makes the controller's tip check stand for the 3 cm brush the tool holds: a tip closer than
# 32 mm to the vase's axis (4 mm tip + 18 mm margin + 10 mm radius) is a protective stop, the brush's
# farthest corner (20.3 mm from the tip, its V face's end) still 1.7 mm from the vase. A class of the
# task, not a built-in (controller/tasks/sweep/classes.py): the task's model's learned "vase" replaces
# the reward and carries this geometry and margin. (The cat, reach 30 mm + margin 10 mm, stays the
# default class for unknown labels: 20 + 18 mm here.)
name: vase
plugin: gaussian
parameters:
  weight: 280.0            # about what wary learn finds from examples/sweep/demos (its width along: 25 mm)
  covariance: [[0.0004, 0.0, 0.0], [0.0, 0.00031, 0.0], [0.0, 0.0, 0.0004]]   # (20 mm)^2 along, (17.5 mm)^2 across
  frame: path
geometry:
  type: cylinder
  radius: 0.010            # m
  length: 0.030            # m, standing along z
safety_margin: 0.018       # m
feature: centre
