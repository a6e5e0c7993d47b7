trajectory: vase_02.csv
frame: PSM1_base
obstacles:
- class: vase
  position:
  - -0.004450625654173665
  - 0.009027951131503592
  - -0.13425011752275448
