# GPS for its window (30 s by default), then IMU only: the baseline the visual update must beat.
sim:
  camera_sim:
    enabled: false
estimator:
  visual:
    mode: none
