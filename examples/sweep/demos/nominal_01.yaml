trajectory: nominal_01.csv
frame: sweep
obstacles: []
