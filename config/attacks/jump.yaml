# Jump: a 50 m horizontal position offset from t = 60 s on (scenarios.md §5).
# Run: vigil run --scenario straight_level --config config/attacks/jump.yaml --out DIR
# Baseline (5σ gate, reset to GPS after 5 s): add --set integrity.mode=baseline
# GPS for the whole flight (sim.gps.available_until_s: -1); the attack starts at 60 s.
sim:
  gps:
    available_until_s: -1
    attack:
      type: jump
      start_s: 60
      magnitude_m: 50
      direction_deg: 90
