trajectory: cat_05.csv
frame: PSM1_base
obstacles:
- class: cat
  position:
  - -5.178815588084193e-05
  - -0.008924863356826537
  - -0.13537079901954122
