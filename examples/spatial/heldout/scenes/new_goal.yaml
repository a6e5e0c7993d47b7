start: [-0.08, -0.06, -0.15]
goal: [0.09, 0.03, -0.16]
duration: 2.973
frame: PSM1_base
obstacles:
- class: cat
  position: [0.00250212988470321, -0.010699320674556093, -0.14450478591323393]
