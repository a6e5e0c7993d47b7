trajectory: nominal_04.csv
frame: PSM1_base
obstacles: []
