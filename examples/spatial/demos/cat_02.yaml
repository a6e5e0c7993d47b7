trajectory: cat_02.csv
frame: PSM1_base
obstacles:
- class: cat
  position:
  - -0.01085358673729759
  - -0.013788319060453387
  - -0.13774315244024973
