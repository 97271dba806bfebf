# Second smoothed refinement from the refined (robust) walker, with a smaller smoothing std.
problem: walking
ga:
  population: 8
  generations: 1
  init_std: 0.0
refine:
  method: smoothed
  iterations: 10
  top_k: 1
  learning_rate: 0.01
  smoothing_std: 0.003
  samples: 16
output:
  dir: runs/refine_fine
