# A robust GA around the refined walker: every candidate scored by its worst of three start speeds.
problem: walking
simulation:
  start_speed_factors: [0.98, 1.0, 1.02]
ga:
  population: 64
  generations: 8
  mutation_std: 0.02
  init_std: 0.02
refine:
  method: none
output:
  dir: runs/robust_ga
