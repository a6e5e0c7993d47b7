trajectory: cat_06.csv
frame: PSM1_base
obstacles:
- class: cat
  position:
  - 0.005278615790215722
  - 0.014266634009396748
  - -0.14136922983332054
