# Stage 2 of economy at a human-like speed: configs/speed_band.yaml again, closer around its result
# (examples/speed_band_run), with a new seed.
#   python -m walkopt.search configs/speed_band_fine.yaml
problem: walking
subject:
  height_m: 1.87              # the paper's subject
  mass_kg: 81.9
simulation:
  timestep_s: 0.0005          # (0, 0.005] s
  gait_cycles: 10             # cost covers exactly this many gait cycles (paper eq. 6-8)
  time_limit_s: 20.0          # not done within this time = not walking
  hip_switch_event: heel_strike   # walks cheaper than II.B.3's max_knee_extension (README)
  chunk_s: 0.5                # rollout chunk for early termination
  start_speed_factors: [0.98, 1.0, 1.02]   # each candidate scored by its worst start: robust walkers
cost:
  speed_range_m_s: [1.0, 1.5] # human-like walking speeds; outside, speed_weight per m/s is added
  speed_weight: 1.0           # 0.1 m/s too slow costs 0.1, about twice the paper's c_mt
ga:
  algorithm: GESMR_GA         # SimpleGA | MR15_GA | SAMR_GA | GESMR_GA (see benchmarks/compare_ga.py)
  population: 256             # GESMR: 255 = 15 groups of 17
  generations: 20
  mutation_std: 0.015         # in the normalized box
  start: examples/speed_band_run/best_params.json   # stage 1: configs/speed_band.yaml
  init_std: 0.015             # close around it: most of the first population walks
  elite_ratio: 0.25
  seed: 1
refine:
  method: smoothed            # smoothed | adam | lbfgs | none (adam/lbfgs follow jax.grad; see README)
  iterations: 12
  top_k: 1                    # best distinct GA candidates to refine
  learning_rate: 0.02         # Adam step in z = logit(x)
  max_grad_norm: 1.0
  smoothing_std: 0.01         # smoothed: perturbation std in the normalized box
  samples: 16                 # smoothed: antithetic pairs per step (33 rollouts a step)
  seed: 1
pick:
  candidates: 8               # best GA/refinement results re-run alone, cheapest first: the first that walks wins
output:
  dir: runs/speed_band_fine
  overwrite: false
devices:
  count: 0                    # 0 = one host device per CPU core
