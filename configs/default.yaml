# The main job: the Endo & Herr walking model, 19 parameters, GA then gradient refinement, started
# around the walking default parameter set (params.defaults()), so the GA spends its generations
# on economy. Every key left out has its built-in default (docs/configuration.md).
#   python -m walkopt.search configs/default.yaml
problem: walking
ga:
  generations: 30             # default 50
  start: default              # around the walking default set, not the literature set
output:
  dir: ../runs/default        # relative to this file's folder, as every path in a config
