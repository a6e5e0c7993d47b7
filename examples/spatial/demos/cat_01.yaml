trajectory: cat_01.csv
frame: PSM1_base
obstacles:
- class: cat
  position:
  - -0.032395380490862304
  - -0.022773791582762073
  - -0.14130282736465305
