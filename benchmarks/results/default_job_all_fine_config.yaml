# The default job (configs/default.yaml) with every stage at the reported time step, 0.5 ms: the
# job before coarse time steps, for the wall-time comparison of docs/performance.md ("Coarse time
# steps: the default job's wall time"). Only the `timestep_s: 0.001` lines are gone.
#   python -m walkopt.search benchmarks/results/default_job_all_fine_config.yaml --seed 0
problem: walking
ga:
  start: literature           # the paper's start: nothing found by an earlier search
  algorithm: SAMR_GA
  population: 128
cost:
  speed_range_m_s: [1.1, 1.4] # human walking speeds (the later stages)
  step_length_range_m: [0.72, 0.85] # human steps at those speeds (the later stages)
stages:
  - name: discover            # MAP-Elites over speed x step length, 3 gait cycles
    kind: discovery
    simulation:
      gait_cycles: 3
      time_limit_s: 8.0
    cost:
      speed_range_m_s: null   # the paper's cost: the map spans every speed and step length
      step_length_range_m: null
    discovery:
      batch: 1024
      generations: 30
      init_std: 0.15
      iso_std: 0.03
  - name: map                 # MAP-Elites at 10 gait cycles from every cell of the first map
    kind: discovery
    cost:
      speed_range_m_s: null
      step_length_range_m: null
    discovery:
      batch: 256
      generations: 10
      starts: 256
      init_std: 0.02
      iso_std: 0.01
  - name: walk                # human speed from three start speeds, around the map's 16 best cells
    simulation:
      start_speed_factors: [0.95, 1.0, 1.05]
    ga:
      generations: 10
      init_std: 0.02
      mutation_std: 0.02
      starts: 16
  - name: economy             # CMA-ES from the walk stage's best, the same cost
    simulation:
      start_speed_factors: [0.95, 1.0, 1.05]
    ga:
      algorithm: CMA_ES
      population: 64
      generations: 60
      init_std: 0.005
      mutation_std: 0.01
      starts: 4
  - name: robust              # the same cost at the reported time step (0.5 ms)
    simulation:
      start_speed_factors: [0.95, 1.0, 1.05]
    ga:
      algorithm: CMA_ES
      population: 64
      generations: 4
      init_std: 0.002
      mutation_std: 0.003
      starts: 4
refine:
  method: none
pick:
  candidates: 16
  restarts: 1
output:
  dir: ../../runs/default_all_fine
