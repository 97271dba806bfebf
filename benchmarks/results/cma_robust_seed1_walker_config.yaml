problem: walking
ga:
  start: discovery_job_seed1_best_params.json
  algorithm: SAMR_GA
  population: 64
cost:
  speed_range_m_s: [1.1, 1.4]
simulation:
  timestep_s: 0.001
  start_speed_factors: [0.95, 1.0, 1.05]
stages:
  - name: start
    ga:
      generations: 1
      init_std: 0.0
  - name: cmarob3
    ga:
      algorithm: CMA_ES
      generations: 25
      mutation_std: 0.01
      init_std: 0.0
refine:
  method: none
pick:
  candidates: 8
  restarts: 1
output:
  dir: ../../runs/cma
