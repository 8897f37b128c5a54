# Meaconing: the genuine stream replayed with a 10 s delay from t = 60 s on.
# Run: vigil run --scenario straight_level --config config/attacks/meaconing.yaml --out DIR
# Baseline (5σ gate, reset to GPS after 5 s): add --set integrity.mode=baseline
# GPS for the whole flight (sim.gps.available_until_s: -1); the attack starts at 60 s.
sim:
  gps:
    available_until_s: -1
    attack:
      type: meaconing
      start_s: 60
      delay_s: 10
