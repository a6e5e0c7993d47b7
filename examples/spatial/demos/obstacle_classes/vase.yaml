# This task's vase: a label of the user's own (no built-in class has it), taught with a bare tool.
# wary learn takes its shape and margin from here (the demonstrations pass about 2.5 cm from its centre,
# outside its keep-out of 12-18 mm: 6 mm radius, or 10 mm half height, + 2 mm margin + the 4 mm tool tip)
# and copies them into the model. Written by examples/spatial/generate.py.
name: vase
plugin: gaussian
parameters:                    # replaced by the learned reward
  weight: 5.0
  covariance: [[0.0001, 0.0, 0.0], [0.0, 0.0001, 0.0], [0.0, 0.0, 0.0001]]   # (10 mm)^2
geometry:
  type: cylinder
  radius: 0.006                # m
  length: 0.020                # m, standing along z
safety_margin: 0.002           # m
