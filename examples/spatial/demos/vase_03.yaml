trajectory: vase_03.csv
frame: PSM1_base
obstacles:
- class: vase
  position:
  - 0.026113582884114767
  - 0.024447315239235955
  - -0.1393798779527585
