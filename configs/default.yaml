# The main job: the Endo & Herr walking model, 19 parameters, GA then gradient refinement.
# Every key left out has its built-in default (docs/configuration.md).
#   python -m walkopt.search configs/default.yaml
problem: walking
output:
  dir: ../runs/default     # relative to this file's folder, as every path in a config
