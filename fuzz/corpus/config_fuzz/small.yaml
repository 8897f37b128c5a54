sim:
  scenario: zigzag_level
  duration_s: 30
estimator:
  visual:
    mode: msckf
