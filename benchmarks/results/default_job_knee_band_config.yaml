# The default job (configs/default.yaml) with a band on the knee stop's share of the stance knee
# moment impulse: a walker pays 0.2 per unit of share above 0.10 (the rollout's, start included),
# so the search from the literature set asks for a knee carried by its clutch units. The second
# map spans speed x that share (the knee band on, speed and step bands off), so its cheapest
# cells, where the walk stage starts, are low-share walkers. With the weight 0.2 a walker's cost
# stays below a faller's (at least about 0.25) for any share up to 0.9 at c_mt 0.07.
# docs/results.md, "The knee on its stop: a band on the stop's share".
#   python -m walkopt.search benchmarks/results/default_job_knee_band_config.yaml --seed 1
problem: walking
ga:
  start: literature           # the paper's start: nothing found by an earlier search
  algorithm: SAMR_GA
  population: 128
cost:
  speed_range_m_s: [1.1, 1.4] # human walking speeds (the later stages)
  step_length_range_m: [0.72, 0.85] # human steps at those speeds (the later stages)
  knee_stop_share_range: [0.0, 0.10] # a knee carried by its clutch units (all but the first map)
  knee_stop_share_weight: 0.2
stages:
  - name: discover            # MAP-Elites over speed x step length, 3 gait cycles, at 1 ms
    kind: discovery
    simulation:
      timestep_s: 0.001
      gait_cycles: 3
      time_limit_s: 8.0
    cost:
      speed_range_m_s: null   # the paper's cost: the map spans every speed and step length
      step_length_range_m: null
      knee_stop_share_range: null
    discovery:
      batch: 1024
      generations: 30
      init_std: 0.15
      iso_std: 0.03
  - name: map                 # MAP-Elites at 10 gait cycles over speed x the knee stop's share
    kind: discovery
    simulation:
      timestep_s: 0.001
    cost:
      speed_range_m_s: null
      step_length_range_m: null
    discovery:
      descriptors: [speed_m_s, knee_stop_share]
      bins: [10, 10]
      lower: [0.6, 0.0]
      upper: [1.6, 0.5]
      batch: 256
      generations: 10
      starts: 256
      init_std: 0.02
      iso_std: 0.01
  - name: walk                # human speed from three start speeds, around the map's 16 best cells
    simulation:
      timestep_s: 0.001
      start_speed_factors: [0.95, 1.0, 1.05]
    ga:
      generations: 10
      init_std: 0.02
      mutation_std: 0.02
      starts: 16
  - name: economy             # CMA-ES from the walk stage's best, the same cost, still at 1 ms
    simulation:
      timestep_s: 0.001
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
  dir: ../../runs/default_knee_band
