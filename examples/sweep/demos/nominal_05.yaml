trajectory: nominal_05.csv
frame: sweep
obstacles: []
