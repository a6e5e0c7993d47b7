trajectory: cat_vase.csv
frame: PSM1_base
obstacles:
- class: cat
  position:
  - -0.029736707215309556
  - -0.01991702963721328
  - -0.137907871045672
- class: vase
  position:
  - 0.030353920250234555
  - 0.03498145901160501
  - -0.13931319307424633
