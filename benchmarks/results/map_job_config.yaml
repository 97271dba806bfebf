# The previous default job (examples/default_run): the two maps, then GA stages at human speed
# (walk at 1 ms from the nominal start, speed at 0.5 ms, robust from three start speeds); kept to
# reproduce its results (docs/results.md).
#   python -m walkopt.search benchmarks/results/map_job_config.yaml
problem: walking
ga:
  start: literature           # the paper's start: nothing found by an earlier search
  algorithm: SAMR_GA
  population: 128
cost:
  speed_range_m_s: [1.1, 1.4] # human walking speeds (the later stages)
stages:
  - name: discover            # MAP-Elites over speed x step length, 3 gait cycles, at 1 ms
    kind: discovery
    simulation:
      timestep_s: 0.001
      gait_cycles: 3
      time_limit_s: 8.0
    cost:
      speed_range_m_s: null   # the paper's cost: the map spans every speed
    discovery:
      batch: 1024
      generations: 30
      init_std: 0.15
      iso_std: 0.03
  - name: map                 # MAP-Elites at 10 gait cycles from every cell of the first map
    kind: discovery
    simulation:
      timestep_s: 0.001
    cost:
      speed_range_m_s: null
    discovery:
      batch: 256
      generations: 10
      starts: 256
      init_std: 0.02
      iso_std: 0.01
  - name: walk                # human speed, around the 10-cycle map's 16 best cells, still at 1 ms
    simulation:
      timestep_s: 0.001
    ga:
      generations: 10
      init_std: 0.02
      mutation_std: 0.02
      starts: 16
  - name: speed               # economy at human speed, at the reported time step (0.5 ms)
    ga:
      generations: 12
      init_std: 0.01
      mutation_std: 0.01
      starts: 4
  - name: robust              # the same cost from the worst of three start speeds
    simulation:
      start_speed_factors: [0.95, 1.0, 1.05]
    ga:
      generations: 6
      init_std: 0.005
      mutation_std: 0.01
refine:
  method: none
pick:
  candidates: 16
  restarts: 1
output:
  dir: ../../runs/map_job
