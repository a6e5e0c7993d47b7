trajectory: nominal_01.csv
frame: PSM1_base
obstacles: []
