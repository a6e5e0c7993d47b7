trajectory: cat_03.csv
frame: PSM1_base
obstacles:
- class: cat
  position:
  - -0.00597497079056809
  - 0.010322702136965942
  - -0.14125011693268338
