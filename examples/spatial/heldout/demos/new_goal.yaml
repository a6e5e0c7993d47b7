trajectory: new_goal.csv
frame: PSM1_base
obstacles:
- class: cat
  position:
  - 0.00250212988470321
  - -0.010699320674556093
  - -0.14450478591323393
