# Map matching through a 600 s GPS denial (issue 13): straight_level lengthened to 700 s, GPS
# 0-30 s, denied 30-630 s, back from 630 s; map fixes from the camera (1 image per 2 s, matched
# against the world texture). Add an attack starting at 630 s to test the integrity monitor
# against the map: --set sim.gps.attack.type=jump --set sim.gps.attack.start_s=630
# --set sim.gps.attack.magnitude_m=50 (or 200), or type=tracking rate_mps=1 for a drag-off.
# Run: vigil run --scenario straight_level --config config/map/reacquisition_600s.yaml \
#        --seed 101 --out DIR          (the degraded map: --set map.degraded=true)
sim:
  trajectory:
    duration_s: 700
  gps:
    available_until_s: -1
    outage:
      start_s: 30
      end_s: 630
map:
  enabled: true
