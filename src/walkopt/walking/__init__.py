"""The walking problem: the Endo & Herr model (`walkopt.model`) as an optimizer's `Objective`.

Between the model and analysis below and the optimizers above (`walkopt.opt`), which see it only
through the `Objective` passed to them:

- `settings`: a config's simulator settings, cost bands and start point;
- `metrics`: the named metrics of a rollout, its energy ledger as a table;
- `batch`: population rollouts with early termination by compaction, and the compiled programs
  kept per simulator;
- `half_step`: the check of a walker's gait at half the time step;
- `objective`: the walking problem of a config as an `Objective`.
"""
