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
  knee_stop_deg: 5.0
  stop_stiffness_nm_per_deg: 40.0
control:
  hip: paper
cost:
  speed_range_m_s:
  - 1.1
  - 1.4
  speed_weight: 1.0
  step_length_range_m: null
  step_length_weight: 1.0
  half_timestep: false
ga:
  algorithm: SAMR_GA
  population: 128
  generations: 50
  mutation_std: 0.01
  start: default
  init_std: 0.01
  starts: 1
  elite_ratio: 0.25
  seed: 0
stages:
- name: speed
  kind: ga
  simulation: {}
  cost: {}
  ga:
    generations: 24
  discovery: {}
- name: robust
  kind: ga
  simulation:
    start_speed_factors:
    - 0.95
    - 1.0
    - 1.05
  cost: {}
  ga:
    generations: 10
    init_std: 0.005
  discovery: {}
discovery:
  descriptors:
  - speed_m_s
  - step_length_m
  lower:
  - 0.2
  - 0.2
  upper:
  - 1.8
  - 1.0
  bins:
  - 16
  - 16
  batch: 1024
  generations: 10
  init_std: 0.1
  iso_std: 0.02
  line_std: 0.2
  walker_share: 0.0
  starts: 1
  seed: 0
refine:
  method: none
  iterations: 12
  top_k: 1
  learning_rate: 0.02
  max_grad_norm: 1.0
  smoothing_std: 0.01
  samples: 16
  seed: 0
  window_s: 0.0
  event_timing: false
pick:
  candidates: 16
  half_timestep: true
  half_timestep_tolerance: 0.02
  restarts: 2
output:
  dir: /work/runs/example_run_j
  overwrite: true
devices:
  count: 0
