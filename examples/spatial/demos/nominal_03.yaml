trajectory: nominal_03.csv
frame: PSM1_base
obstacles: []
