# Re-acquisition: GPS denied for 600 s (30-630 s) on a 700 s flight, then genuine fixes return.
# Run: vigil run --scenario straight_level --config config/attacks/reacquisition_600s.yaml --out DIR
# Baseline (5σ gate, reset to GPS after 5 s): add --set integrity.mode=baseline
# GPS for the whole flight (sim.gps.available_until_s: -1).
# Use with the straight_level scenario: the flight is lengthened to 700 s here.
sim:
  trajectory:
    duration_s: 700
  gps:
    available_until_s: -1
    outage:
      start_s: 30
      end_s: 630
