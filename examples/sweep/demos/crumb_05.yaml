trajectory: crumb_05.csv
frame: sweep
obstacles:
- class: crumb
  position:
  - 0.04283
  - -0.01647
