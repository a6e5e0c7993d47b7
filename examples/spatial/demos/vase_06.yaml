trajectory: vase_06.csv
frame: PSM1_base
obstacles:
- class: vase
  position:
  - -0.03173816514425769
  - -0.023534322210545647
  - -0.14030801021944972
