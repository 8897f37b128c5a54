# Ramp (drag-off): an offset growing at 2 m/s from t = 60 s on.
# Run: vigil run --scenario straight_level --config config/attacks/ramp.yaml --out DIR
# Baseline (5σ gate, reset to GPS after 5 s): add --set integrity.mode=baseline
# GPS for the whole flight (sim.gps.available_until_s: -1); the attack starts at 60 s.
sim:
  gps:
    available_until_s: -1
    attack:
      type: ramp
      start_s: 60
      rate_mps: 2
      direction_deg: 90
