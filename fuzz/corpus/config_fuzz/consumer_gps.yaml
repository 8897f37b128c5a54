# The "consumer" GPS variant of scenarios.md §1: 1.5 m horizontal, 3 m vertical per fix.
sim:
  gps:
    sigma_horizontal_m: 1.5
    sigma_vertical_m: 3.0
