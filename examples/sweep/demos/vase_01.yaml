trajectory: vase_01.csv
frame: sweep
obstacles:
- class: vase
  position:
  - 0.07877
  - 0.01861
