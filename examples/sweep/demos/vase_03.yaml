trajectory: vase_03.csv
frame: sweep
obstacles:
- class: vase
  position:
  - 0.07052
  - -0.00902
