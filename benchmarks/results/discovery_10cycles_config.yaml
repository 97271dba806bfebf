problem: walking
simulation:
  timestep_s: 0.001
ga:
  start: literature
stages:
  - name: discover
    kind: discovery
    discovery:
      batch: 1024
      generations: 12
      init_std: 0.15
      iso_std: 0.03
      line_std: 0.2
refine:
  method: none
pick:
  candidates: 8
output:
  dir: ../../runs/discovery_10cycles
