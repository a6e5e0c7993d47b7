trajectory: vase_05.csv
frame: PSM1_base
obstacles:
- class: vase
  position:
  - 0.013351001707540888
  - 0.015985141846250512
  - -0.136563771820441
