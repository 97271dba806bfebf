# discovery from the literature set with a horizon curriculum: 3 gait cycles in the map, then 10
problem: walking
simulation:
  timestep_s: 0.001
ga:
  start: literature
  algorithm: SAMR_GA
  population: 128
stages:
  - name: discover
    kind: discovery
    simulation:
      gait_cycles: 3
      time_limit_s: 8.0
    discovery:
      batch: 1024
      generations: 30
      init_std: 0.15
      iso_std: 0.03
      line_std: 0.2
  - name: walk
    ga:
      generations: 10
      init_std: 0.02
      mutation_std: 0.02
      starts: 16
refine:
  method: none
pick:
  candidates: 16
output:
  dir: ../../runs/discovery_curriculum
