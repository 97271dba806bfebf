# The knee on its stop: MAP-Elites over speed x the stance knee's stop share (the knee
# hyperextension stop's part of the stance knee's absolute moment impulse, walkopt.opt.discovery)
# around the default job's walker, so that the map shows what a knee carried by its clutch units
# costs (docs/results.md, "The knee on its stop").
#   python -m walkopt.search configs/knee_map.yaml
problem: walking
ga:
  start: ../benchmarks/results/default_job_leaner_seed1_best_params.json  # the default job's
  # seed-1 walker of the leaner step (stop share 0.28), around which the shipped map was made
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
output:
  dir: ../runs/knee_map       # relative to this file's folder
