trajectory: cat_04.csv
frame: PSM1_base
obstacles:
- class: cat
  position:
  - 0.015945038123375763
  - 0.018976234141645395
  - -0.14373656228084827
