# Jamming: σ grows ×10 over 5 s from t = 60 s, then no fixes for 30 s; genuine GPS returns at 90 s.
# Run: vigil run --scenario straight_level --config config/attacks/jamming.yaml --out DIR
# Baseline (5σ gate, reset to GPS after 5 s): add --set integrity.mode=baseline
# GPS for the whole flight (sim.gps.available_until_s: -1); the attack starts at 60 s.
sim:
  gps:
    available_until_s: -1
    attack:
      type: jamming
      start_s: 60
      duration_s: 30
      jamming_growth_s: 5
      jamming_noise_factor: 10
