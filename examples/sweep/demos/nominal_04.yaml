trajectory: nominal_04.csv
frame: sweep
obstacles: []
