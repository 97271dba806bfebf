"""The objective a config names: a synthetic test problem or the walking model.

Above both the optimizers (`walkopt.opt`, which take the objective) and the walking problem
(`walkopt.walking`, which builds one).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from walkopt.config import Config
from walkopt.model import params
from walkopt.objective import Objective
from walkopt.opt import synthetic
from walkopt.walking import objective as walking


def make_objective(cfg: Config) -> Objective:
    """The objective named by `cfg.problem`; a test problem starts from the box's center, or from
    the parameter file that `ga.start` names. A test problem of the walking model's dimension
    writes and names its points as the walking model's parameters."""
    if cfg.problem == "walking":
        return walking.walking_objective(cfg)
    objective = synthetic.sphere() if cfg.problem == "sphere" else synthetic.rastrigin()
    if objective.dim == params.DIM:
        objective = dataclasses.replace(
            objective, save=params.PAPER.save, parameters=params.PAPER.named
        )
    if not cfg.ga.start.endswith(".json"):
        return objective
    x0 = np.asarray(params.to_normalized(params.load_json(cfg.ga.start)), np.float32)
    return dataclasses.replace(objective, x0=x0)
