trajectory: nominal_05.csv
frame: PSM1_base
obstacles: []
