# The main job started from the walking default set instead of the literature set: the GA spends
# its generations on economy, not on finding a walker.
#   python -m walkopt.search configs/from_default.yaml
problem: walking
ga:
  generations: 30             # default 50
  start: default              # around the walking default set, not the literature set
output:
  dir: ../runs/from_default
