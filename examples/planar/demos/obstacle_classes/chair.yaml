# The planar examples' chair: a leg 2 cm across, which the demonstrator passes about 2.5 cm from
# (its centre). wary learn uses this class instead of the built-in chair (a 3 x 3 cm box, whose corners
# would put the demonstrations inside its keep-out) and copies its geometry and margin into the model.
# Written by examples/generate.py.
name: chair
plugin: gaussian
parameters:                    # replaced by the learned reward
  weight: 5.0
  covariance: [[0.000064, 0.0, 0.0], [0.0, 0.000064, 0.0], [0.0, 0.0, 0.000064]]   # (8 mm)^2
geometry:
  type: cylinder
  radius: 0.010                # m
  length: 0.040                # m, standing along z
safety_margin: 0.003           # m
