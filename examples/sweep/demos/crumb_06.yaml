trajectory: crumb_06.csv
frame: sweep
obstacles:
- class: crumb
  position:
  - 0.05404
  - 0.0085
