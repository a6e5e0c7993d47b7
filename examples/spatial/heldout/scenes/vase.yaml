start: [-0.08, -0.06, -0.15]
goal: [0.08, 0.07, -0.15]
duration: 3.326
frame: PSM1_base
obstacles:
- class: vase
  position: [0.014441933400182447, 0.026367945610173846, -0.1379658660785179]
