problem: walking
ga:
  start: default
  algorithm: SAMR_GA
  population: 128
  init_std: 0.01
  mutation_std: 0.01
cost:
  speed_range_m_s: [1.1, 1.4]
stages:
  - name: speed
    simulation:
      timestep_s: 0.001
    ga:
      generations: 24
  - name: robust
    simulation:
      timestep_s: 0.001
      start_speed_factors: [0.95, 1.0, 1.05]
    ga:
      generations: 10
      init_std: 0.005
  - name: fine
    simulation:
      start_speed_factors: [0.95, 1.0, 1.05]
    ga:
      generations: 2
      init_std: 0.005
refine:
  method: none
pick:
  candidates: 16
  restarts: 2
output:
  dir: ../../runs/coarse_steps_seed0
