# The main job scored for robustness: each candidate walks from three start speeds, worst counts.
#   python -m walkopt.search configs/robust.yaml
problem: walking
ga:
  start: default              # around the walking default set
simulation:
  start_speed_factors: [0.98, 1.0, 1.02]   # each candidate scored by its worst start (3x the rollouts)
output:
  dir: ../runs/robust
