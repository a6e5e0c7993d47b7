trajectory: nominal_06.csv
frame: PSM1_base
obstacles: []
