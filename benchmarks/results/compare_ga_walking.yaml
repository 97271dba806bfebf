# The walking problem of the default job's first stage (benchmarks/compare_ga.py --problem walking):
# around the walking default set, with the human speed band in the cost, one start.
problem: walking
ga:
  start: default
cost:
  speed_range_m_s: [1.1, 1.4]
