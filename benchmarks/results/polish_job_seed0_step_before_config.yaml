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
  speed_range_m_s:
  - 1.1
  - 1.4
  speed_weight: 1.0
ga:
  algorithm: SAMR_GA
  population: 128
  generations: 50
  mutation_std: 0.01
  start: default
  init_std: 0.01
  elite_ratio: 0.25
  seed: 0
stages:
- name: speed
  simulation: {}
  cost: {}
  ga:
    generations: 24
- name: robust
  simulation:
    start_speed_factors:
    - 0.95
    - 1.0
    - 1.05
  cost: {}
  ga:
    generations: 10
    init_std: 0.005
refine:
  method: none
  iterations: 12
  top_k: 1
  learning_rate: 0.02
  max_grad_norm: 1.0
  smoothing_std: 0.01
  samples: 16
  seed: 0
pick:
  candidates: 8
  half_timestep: true
  half_timestep_tolerance: 0.02
output:
  dir: /work/runs/s0
  overwrite: false
devices:
  count: 0
