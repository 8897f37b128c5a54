# Re-acquisition: GPS denied for 60 s (30-90 s), then genuine fixes return.
# Run: vigil run --scenario straight_level --config config/attacks/reacquisition_60s.yaml --out DIR
# Baseline (5σ gate, reset to GPS after 5 s): add --set integrity.mode=baseline
# GPS for the whole flight (sim.gps.available_until_s: -1).
sim:
  gps:
    available_until_s: -1
    outage:
      start_s: 30
      end_s: 90
