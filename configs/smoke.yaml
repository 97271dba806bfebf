# Quick end-to-end check of the walking pipeline (well under a minute).
#   python -m walkopt.search configs/smoke.yaml
problem: walking
simulation:
  gait_cycles: 1
  time_limit_s: 3.0
ga:
  population: 8
  generations: 2
refine:
  iterations: 2
  samples: 4                  # 9 rollouts a step
output:
  dir: ../runs/smoke
