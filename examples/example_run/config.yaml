problem: walking
subject:
  height_m: 1.87
  mass_kg: 81.9
simulation:
  timestep_s: 0.0005
  gait_cycles: 10
  time_limit_s: 20.0
  hip_switch_event: max_knee_extension
  chunk_s: 0.5
  start_speed_factors:
  - 1.0
cost:
  speed_range_m_s: null
  speed_weight: 1.0
ga:
  algorithm: GESMR_GA
  population: 256
  generations: 30
  mutation_std: 0.05
  start: default
  init_std: 0.1
  elite_ratio: 0.25
  seed: 0
refine:
  method: smoothed
  iterations: 12
  top_k: 1
  learning_rate: 0.02
  max_grad_norm: 1.0
  smoothing_std: 0.01
  samples: 16
  seed: 0
pick:
  candidates: 8
output:
  dir: ../../runs/default
  overwrite: false
devices:
  count: 0
