trajectory: crumb_03.csv
frame: sweep
obstacles:
- class: crumb
  position:
  - 0.03146
  - -0.00281
