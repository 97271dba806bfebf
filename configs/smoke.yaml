# Quick end-to-end check of the walking pipeline (2 to 3 minutes the first time, mostly
# compiling; a minute from the compilation cache): a small discovery stage (MAP-Elites, two
# generations of 8), a short GA stage around the archive's two best cells (with a speed band in
# its cost), two refinement steps, the final pick.
#   python -m walkopt.search configs/smoke.yaml
problem: walking
simulation:
  gait_cycles: 1
  time_limit_s: 3.0
ga:
  population: 8
  generations: 2
stages:
  - name: discover
    kind: discovery
    discovery:
      batch: 8                # the GA's batch shape: no program of its own to compile
      generations: 2
      bins: [4, 4]
  - name: speed
    cost:
      speed_range_m_s: [1.1, 1.4]
    ga:
      generations: 1
      init_std: 0.05
      starts: 2
refine:
  iterations: 2
  samples: 3                  # 7 rollouts a step: with its padding, the GA's batch shape (8)
pick:
  candidates: 1               # the walker is also re-run at half the time step
output:
  dir: ../runs/smoke
