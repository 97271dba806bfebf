# Economy at a human-like speed: the robust heel-strike walker's search, with a speed band in the
# cost, started around that walker (examples/robust_heel_strike_run, 0.83 m/s, c_mt 0.061).
#   python -m walkopt.search configs/speed_band.yaml
problem: walking
simulation:
  hip_switch_event: heel_strike            # walks cheaper than II.B.3's max_knee_extension (README)
  start_speed_factors: [0.98, 1.0, 1.02]   # each candidate scored by its worst start: robust walkers
cost:
  speed_range_m_s: [1.0, 1.5] # human-like speeds; outside, speed_weight (1.0) per m/s is added
ga:
  generations: 40
  mutation_std: 0.03          # in the normalized box
  start: ../examples/robust_heel_strike_run/best_params.json   # the robust heel-strike walker
  init_std: 0.03              # close around it: most of the first population walks
output:
  dir: ../runs/speed_band
