# Intermittent GPS: 10 s of fixes, then 60 s without, over a 10 km flight (400 s at 25 m/s).
# Run: vigil run --scenario straight_level --config config/attacks/intermittent_gps.yaml --out DIR
# The fixes inside the outages are withheld from the filter and the back end (run.gps_outages)
# and kept to measure against; metrics backend_ate_outage_m and filter_ate_outage_m compare the
# written trajectory and the filter's live output over them.
sim:
  trajectory:
    duration_s: 400
  gps:
    available_until_s: -1
run:
  gps_outages: "10:60,80:60,150:60,220:60,290:60,360:40"
