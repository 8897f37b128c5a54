# Freeze: the reported position held at its t = 60 s value.
# Run: vigil run --scenario straight_level --config config/attacks/freeze.yaml --out DIR
# Baseline (5σ gate, reset to GPS after 5 s): add --set integrity.mode=baseline
# GPS for the whole flight (sim.gps.available_until_s: -1); the attack starts at 60 s.
sim:
  gps:
    available_until_s: -1
    attack:
      type: freeze
      start_s: 60
