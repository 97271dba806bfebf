# Optimizer test problem: 19-D sphere, minimum 0 at 0.3 in the normalized box (a few seconds).
#   python -m walkopt.search configs/sphere.yaml
problem: sphere
ga:
  algorithm: SAMR_GA
  population: 32
  generations: 20
  init_std: 0.05
refine:
  method: lbfgs               # a smooth problem: jax.grad is exact
  iterations: 10
  top_k: 2
output:
  dir: ../runs/sphere
devices:
  count: 1
