# The paper hip's swing as a map: from the literature set with the paper's hip controller (the
# default job's first map: speed x step length, 3 gait cycles), then a map at 10 gait cycles over
# speed x the swing hip flexion peak (`hip_swing_peak_deg`; Winter: 21.9 deg, CGM2.3: 37.0), with
# the paper's cost. Its cells keep the cheapest walker of each speed and swing.
# hip_swing_map_config.yaml is this map for the reflex hip controller.
# docs/results.md, "The swing thigh against CGM2.3's: a map for each hip controller".
#   python -m walkopt.search benchmarks/results/hip_swing_map_paper_config.yaml --seed 1
problem: walking
ga:
  start: literature           # the paper's start: nothing found by an earlier search
cost:
  speed_range_m_s: null       # the paper's cost: the maps span every speed
stages:
  - name: discover            # MAP-Elites over speed x step length, 3 gait cycles, at 1 ms
    kind: discovery
    simulation:
      timestep_s: 0.001
      gait_cycles: 3
      time_limit_s: 8.0
    discovery:
      batch: 1024
      generations: 30
      init_std: 0.15
      iso_std: 0.03
  - name: hip_swing           # 10 gait cycles from the first map's cells, over speed x hip swing
    kind: discovery
    simulation:
      timestep_s: 0.001
    discovery:
      descriptors: [speed_m_s, hip_swing_peak_deg]
      bins: [10, 10]
      lower: [0.6, 10.0]
      upper: [1.6, 60.0]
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
  dir: ../../runs/hip_swing_map_paper  # relative to this file's folder
