# Quick end-to-end check of the walking pipeline (well under a minute).
problem: walking
simulation:
  gait_cycles: 1
  time_limit_s: 3.0
ga:
  population: 8
  generations: 2
refine:
  method: smoothed
  iterations: 2
  top_k: 1
  samples: 4
output:
  dir: runs/smoke
