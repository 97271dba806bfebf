# Stage 2 of economy at a human-like speed: configs/speed_band.yaml again, closer around its result
# (examples/speed_band_run), with a new seed.
#   python -m walkopt.search configs/speed_band_fine.yaml
problem: walking
simulation:
  hip_switch_event: heel_strike            # as in configs/speed_band.yaml
  start_speed_factors: [0.98, 1.0, 1.02]
cost:
  speed_range_m_s: [1.0, 1.5]
ga:
  generations: 20
  mutation_std: 0.015         # half of stage 1's
  start: ../examples/speed_band_run/best_params.json   # stage 1: configs/speed_band.yaml
  init_std: 0.015             # half of stage 1's: most of the first population walks
  seed: 1                     # a new seed
refine:
  seed: 1
output:
  dir: ../runs/speed_band_fine
