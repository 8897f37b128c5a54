# Map matching (issue 13): the 10 km straight flight (straight_level_long, 400 s), GPS lost at
# 30 s, the camera's images rendered every 2 s over the world texture (images.render: the Pix4D
# orthophoto when the shared data is present) and matched against the map; the landmark camera
# keeps the visual-inertial odometry between fixes.
# Run: vigil run --scenario straight_level_long --config config/map/straight_level_long.yaml \
#        --seed 101 --out DIR          (the degraded map: --set map.degraded=true)
map:
  enabled: true
