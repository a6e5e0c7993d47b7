trajectory: crumb_01.csv
frame: sweep
obstacles:
- class: crumb
  position:
  - 0.03951
  - 0.01347
