trajectory: cat.csv
frame: PSM1_base
obstacles:
- class: cat
  position:
  - -0.0010143004787468853
  - -0.0023560866788826383
  - -0.13829213283695294
