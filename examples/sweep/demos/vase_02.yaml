trajectory: vase_02.csv
frame: sweep
obstacles:
- class: vase
  position:
  - 0.09102
  - -0.01813
