# The sweeping task (written by examples/sweep/generate.py; see controller/tasks/sweep/scene.py)
start: [0.0, 0.0]
goal: [0.142, 0.0]
duration: 4.0
frame: sweep
plane_origin: [-0.065, 0.0, -0.15]
obstacles:
- class: crumb
  position: [0.04244, 0.01352]
- class: vase
  position: [0.08687, -0.01589]
- class: crumb
  position: [0.03448, -0.00869]
- class: crumb
  position: [0.05716, 0.01945]
sweep:
  table_below_plane: 0.02
  brush: {depth: 0.01, width: 0.03}
  pan:
    mouth: [0.13, 0.0]
    depth: 0.05
    width: 0.06
