trajectory: vase_05.csv
frame: sweep
obstacles:
- class: vase
  position:
  - 0.08359
  - -0.02372
