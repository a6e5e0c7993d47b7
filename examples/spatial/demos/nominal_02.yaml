trajectory: nominal_02.csv
frame: PSM1_base
obstacles: []
