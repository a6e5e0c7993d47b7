trajectory: vase_06.csv
frame: sweep
obstacles:
- class: vase
  position:
  - 0.08275
  - 0.01239
