# The paper's method: the GA searches from the literature parameter set (50 generations), then the
# gradient refinement. On the energy-true model it has not found a walker yet (docs/results.md).
#   python -m walkopt.search configs/paper.yaml
problem: walking
output:
  dir: ../runs/paper
