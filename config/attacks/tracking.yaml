# Tracking spoofer: true position for 10 s from t = 60 s (no step), then a 1 m/s drag-off.
# Run: vigil run --scenario straight_level --config config/attacks/tracking.yaml --out DIR
# Baseline (5σ gate, reset to GPS after 5 s): add --set integrity.mode=baseline
# GPS for the whole flight (sim.gps.available_until_s: -1); the attack starts at 60 s.
sim:
  gps:
    available_until_s: -1
    attack:
      type: tracking
      start_s: 60
      capture_s: 10
      rate_mps: 1
      direction_deg: 90
