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
  step_length_range_m:
  - 0.72
  - 0.85
  step_length_weight: 1.0
  half_timestep: false
ga:
  algorithm: SAMR_GA
  population: 128
  generations: 50
  mutation_std: 0.05
  start: literature
  init_std: 0.1
  starts: 1
  elite_ratio: 0.25
  seed: 1
stages:
- name: discover
  kind: discovery
  simulation:
    timestep_s: 0.001
    gait_cycles: 3
    time_limit_s: 8.0
  cost:
    speed_range_m_s: null
    step_length_range_m: null
  ga: {}
  discovery:
    batch: 1024
    generations: 30
    init_std: 0.15
    iso_std: 0.03
- name: map
  kind: discovery
  simulation:
    timestep_s: 0.001
  cost:
    speed_range_m_s: null
    step_length_range_m: null
  ga: {}
  discovery:
    batch: 256
    generations: 10
    starts: 256
    init_std: 0.02
    iso_std: 0.01
- name: walk
  kind: ga
  simulation:
    timestep_s: 0.001
    start_speed_factors:
    - 0.95
    - 1.0
    - 1.05
  cost: {}
  ga:
    generations: 10
    init_std: 0.02
    mutation_std: 0.02
    starts: 16
  discovery: {}
- name: economy
  kind: ga
  simulation:
    timestep_s: 0.001
    start_speed_factors:
    - 0.95
    - 1.0
    - 1.05
  cost: {}
  ga:
    algorithm: CMA_ES
    population: 64
    generations: 60
    init_std: 0.005
    mutation_std: 0.01
    starts: 4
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
    algorithm: CMA_ES
    population: 64
    generations: 4
    init_std: 0.002
    mutation_std: 0.003
    starts: 4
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
  seed: 1
refine:
  method: none
  iterations: 12
  top_k: 1
  learning_rate: 0.02
  max_grad_norm: 1.0
  smoothing_std: 0.01
  samples: 16
  seed: 1
  window_s: 0.0
  event_timing: false
pick:
  candidates: 16
  half_timestep: true
  half_timestep_tolerance: 0.02
  restarts: 1
output:
  dir: /work/runs/default_seed1_j
  overwrite: true
devices:
  count: 0
