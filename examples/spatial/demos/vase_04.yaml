trajectory: vase_04.csv
frame: PSM1_base
obstacles:
- class: vase
  position:
  - -0.015283671822103278
  - -0.009739355518750855
  - -0.140739857360549
