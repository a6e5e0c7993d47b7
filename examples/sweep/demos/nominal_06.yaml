trajectory: nominal_06.csv
frame: sweep
obstacles: []
