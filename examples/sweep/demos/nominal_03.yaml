trajectory: nominal_03.csv
frame: sweep
obstacles: []
