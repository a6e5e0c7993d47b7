trajectory: crumb_04.csv
frame: sweep
obstacles:
- class: crumb
  position:
  - 0.0572
  - 0.02145
