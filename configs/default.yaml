# The main job: the Endo & Herr walking model, 19 parameters, GA then gradient refinement.
#   python -m walkopt.search configs/default.yaml
problem: walking
subject:
  height_m: 1.87              # the paper's subject
  mass_kg: 81.9
simulation:
  timestep_s: 0.0005          # (0, 0.005] s
  gait_cycles: 10             # cost covers exactly this many gait cycles (paper eq. 6-8)
  time_limit_s: 20.0          # not done within this time = not walking
  hip_switch_event: max_knee_extension   # paper II.B.3; heel_strike follows its Discussion
  chunk_s: 0.5                # rollout chunk for early termination
  start_speed_factors: [1.0]  # the paper's single start; e.g. [1.0, 0.99, 1.01] asks for robust walkers
cost:
  speed_range_m_s: null       # [low, high] m/s adds speed_weight per m/s outside it; null: the paper's cost
  speed_weight: 1.0
ga:
  algorithm: GESMR_GA         # SimpleGA | MR15_GA | SAMR_GA | GESMR_GA (see benchmarks/compare_ga.py)
  population: 256             # GESMR: 255 = 15 groups of 17
  generations: 50
  mutation_std: 0.05          # in the normalized box
  start: literature           # initial population around: literature | default (the walking set)
  init_std: 0.1               # spread of the initial population around the start
  elite_ratio: 0.25
  seed: 0
refine:
  method: smoothed            # smoothed | adam | lbfgs | none (adam/lbfgs follow jax.grad; see README)
  iterations: 12
  top_k: 1                    # best distinct GA candidates to refine
  learning_rate: 0.02         # Adam step in z = logit(x)
  max_grad_norm: 1.0
  smoothing_std: 0.01         # smoothed: perturbation std in the normalized box
  samples: 16                 # smoothed: antithetic pairs per step (33 rollouts a step)
  seed: 0
pick:
  candidates: 8               # best GA/refinement results re-run alone, cheapest first: the first that walks wins
output:
  dir: runs/default
  overwrite: false
devices:
  count: 0                    # 0 = one host device per CPU core
