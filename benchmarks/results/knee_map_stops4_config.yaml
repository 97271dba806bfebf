# The knee map (configs/knee_map.yaml) with every joint stop's stiffness at 4 N*m/deg
# instead of 40 (docs/results.md, "The knee on its stop: the stop's angle and stiffness").
#   python -m walkopt.search benchmarks/results/knee_map_stops4_config.yaml
problem: walking
ga:
  start: default_job_leaner_seed1_best_params.json  # the default job's seed-1 walker of the leaner step (found at 5 deg)
cost:
  speed_range_m_s: null       # the paper's cost: the map spans every speed and stop share
stages:
  - name: knee_map            # 10 gait cycles at 1 ms, from the nominal start
    kind: discovery
    simulation:
      timestep_s: 0.001
      gait_cycles: 10
    discovery:
      descriptors: [speed_m_s, knee_stop_share]
      bins: [10, 10]
      lower: [0.6, 0.0]
      upper: [1.6, 0.5]
      batch: 256
      generations: 12
      init_std: 0.05
      iso_std: 0.02
refine:
  method: none
pick:
  candidates: 4               # the map's cheapest walkers tried at half the time step
simulation:
  stop_stiffness_nm_per_deg: 4  # N*m/deg, every joint stop (default 40)
output:
  dir: ../../runs/knee_map_stops4  # relative to this file's folder
