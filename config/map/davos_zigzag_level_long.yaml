# Map matching over the Davos relief (issue 13): the 10 km zig-zag flight (zigzag_level_long,
# 400 s) over the real Davos elevation model (sim.terrain: landmarks, rendered images and the
# map's ground heights all on it; the 5.6 × 5 km model continues as its mirror image beyond its
# edges), GPS lost at 30 s, the camera's images rendered every 2 s over the world texture draped
# on the relief and matched against the map; the landmark camera keeps the visual-inertial
# odometry between fixes. The flight starts 2.4 km south of the model's centre heading north and
# follows the terrain (smoothed over 300 m) at 150 m or more above it; --set
# sim.terrain.altitude=constant flies level instead, clearing the highest ground by 150 m.
# Run: vigil run --config config/map/davos_zigzag_level_long.yaml --seed 101 --out DIR
#        (the degraded map: --set map.degraded=true)
# The model is read from ../shared/data (run from the project root) or --set sim.terrain.dem=PATH.
sim:
  scenario: zigzag_level_long
  terrain:
    dem: ../shared/data/terrain/davos_dem_10m.tif
    start_north_m: -2400
    start_east_m: 0
    altitude: follow
    follow_smoothing_m: 300
map:
  enabled: true
