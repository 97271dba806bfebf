problem: walking
subject:
  height_m: 1.87
  mass_kg: 81.9
simulation:
  timestep_s: 0.0005
  gait_cycles: 10
  time_limit_s: 20.0
  hip_switch_event: heel_strike
  chunk_s: 0.5
  start_speed_factors:
  - 0.98
  - 1.0
  - 1.02
cost:
  speed_range_m_s:
  - 1.0
  - 1.5
  speed_weight: 1.0
ga:
  algorithm: GESMR_GA
  population: 256
  generations: 20
  mutation_std: 0.015
  start: ../speed_band_run/best_params.json
  init_std: 0.015
  elite_ratio: 0.25
  seed: 1
refine:
  method: smoothed
  iterations: 12
  top_k: 1
  learning_rate: 0.02
  max_grad_norm: 1.0
  smoothing_std: 0.01
  samples: 16
  seed: 1
pick:
  candidates: 8
output:
  dir: runs/speed_band_fine
  overwrite: false
devices:
  count: 0
