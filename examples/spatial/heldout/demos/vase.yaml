trajectory: vase.csv
frame: PSM1_base
obstacles:
- class: vase
  position:
  - 0.014441933400182447
  - 0.026367945610173846
  - -0.1379658660785179
