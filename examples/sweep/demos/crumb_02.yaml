trajectory: crumb_02.csv
frame: sweep
obstacles:
- class: crumb
  position:
  - 0.04962
  - -0.01045
