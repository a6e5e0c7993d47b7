trajectory: nominal_02.csv
frame: sweep
obstacles: []
