# The robust stage alone in a box with l_opt_ap down to 0.01 m (docs/results.md, "The soleus
# fibre-length bound"); runs only with that bound widened in walkopt/model/params.py.
problem: walking
ga:
  start: retune_lopt_short_start.json  # the other run: retune_lopt_as_found_start.json
  algorithm: SAMR_GA
  population: 128
  init_std: 0.005
  mutation_std: 0.01
  generations: 10
  seed: 0
cost:
  speed_range_m_s: [1.1, 1.4]
simulation:
  start_speed_factors: [0.95, 1.0, 1.05]
refine:
  method: none
pick:
  candidates: 16
output:
  dir: ../../runs/retune_lopt
