# The previous main job: a staged search for a robust, economical walker at human walking speed
# around the walking default parameter set (params.defaults(), a walker an earlier model's search
# found), kept to reproduce its results (docs/results.md).
#   python -m walkopt.search configs/polish.yaml
problem: walking
ga:
  start: default              # around the walking default set, not the literature set
  algorithm: SAMR_GA          # self-adaptive mutation rates (docs/results.md: the GAs compared)
  population: 128
  init_std: 0.01              # the walking island is narrow: at 0.01 about 60 % of the start
                              # set's neighbours walk 10 cycles, at 0.04 about 10 %
  mutation_std: 0.01          # the initial mutation std (adapted per member)
cost:
  speed_range_m_s: [1.1, 1.4] # human walking speeds: 1 per m/s outside the band is added to c_mt
stages:
  - name: speed               # to human speed and economy, from the nominal start
    ga:
      generations: 24
  - name: robust              # the same cost from the worst of three start speeds
    simulation:
      start_speed_factors: [0.95, 1.0, 1.05]
    ga:
      generations: 10
      init_std: 0.005
refine:
  method: none                # docs/results.md: what the refinement gains per rollout
pick:
  candidates: 16              # walkers tried at half the time step (seed 3 needed its 10th best)
  restarts: 2                 # no walker passes: the robust stage again at half the time step
output:
  dir: ../runs/polish        # relative to this file's folder, as every path in a config
