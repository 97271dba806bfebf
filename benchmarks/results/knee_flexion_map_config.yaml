# The knee's flexion and its timing, as a map: from the literature set, the default job's first
# map (speed x step length, 3 gait cycles), then a map at 10 gait cycles over how far the stance
# knee flexes (`knee_peak_deg`, the mean stance flexion peak; human about 15-20 deg, the
# hyperextension stop at 5) and when (`knee_peak_pct`, % of the cycle after heel strike; human
# about 10-20 %). The timing of a knee that rests near its stop is not a flexion's; this map puts
# each timing beside its flexion. Its cells keep the cheapest walker at human speed and step (the
# default job's bands).
# docs/results.md, "The knee's flexion: a map over the stance flexion peak and its timing".
#   python -m walkopt.search benchmarks/results/knee_flexion_map_config.yaml --seed 1
problem: walking
ga:
  start: literature           # the paper's start: nothing found by an earlier search
cost:
  speed_range_m_s: [1.1, 1.4] # human walking speeds (the second map)
  step_length_range_m: [0.72, 0.85] # human steps at those speeds (the second map)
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
    discovery:
      batch: 1024
      generations: 30
      init_std: 0.15
      iso_std: 0.03
  - name: knee_flexion        # 10 gait cycles from the first map's cells, over the flexion x its time
    kind: discovery
    simulation:
      timestep_s: 0.001
    discovery:
      descriptors: [knee_peak_deg, knee_peak_pct]
      bins: [10, 8]
      lower: [5.0, 0.0]
      upper: [30.0, 40.0]
      batch: 256
      generations: 20
      starts: 256
      init_std: 0.02
      iso_std: 0.01
      walker_share: 0.5       # half the parents from the walkers' cells
refine:
  method: none
pick:
  candidates: 8               # the map's cheapest walkers tried at half the time step
output:
  dir: ../../runs/knee_flexion_map  # relative to this file's folder
