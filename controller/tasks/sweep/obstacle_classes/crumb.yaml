# Object A of the sweeping task: a crumb (a 10 x 10 x 8 mm plastic block) that the brush pushes into the
# dust pan. Its reward is learned (learned: true): wary learn fits an attracting Gaussian term (negative
# weight, covariance in the path frame) from the demonstrations in which the person sweeps crumbs into
# the pan; this file holds no weight or covariance. What is set here comes from the shapes: the crumb's
# box and the standoff (where the crumb sits in the middle of the brush's V face: scene.push_standoff,
# 5 mm half depth + 5 mm x tan 30 degrees + 5 mm half size). The catch (4 mm: within it of the line
# behind the crumb the brush is not pulled sideways, since the V face keeps a crumb in the middle) is a
# setting of the push feature, not of the reward, and is not derived. A class of the task,
# not a built-in (controller/tasks/sweep/classes.py): the task learns with it, and its model's learned
# "crumb" carries this geometry, standoff, catch and collision_check. The robot is meant to touch it, so
# the controller's safety check leaves it out.
name: crumb
plugin: gaussian
learned: true
geometry:
  type: box
  size: [0.010, 0.010, 0.008]   # m
safety_margin: 0.0
feature: push
standoff: 0.013            # m: scene.push_standoff of the brush and the crumb's half size
catch: 0.004               # m: the V face keeps the crumb in the middle; within 4 mm of the line it is not pulled sideways
collision_check: false
