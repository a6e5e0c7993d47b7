trajectory: vase_04.csv
frame: sweep
obstacles:
- class: vase
  position:
  - 0.10062
  - 0.02539
