"""The objective a config names: a synthetic test problem or the walking model."""

from __future__ import annotations

from walkopt.config import Config
from walkopt.opt import synthetic, walking
from walkopt.opt.objective import Objective


def make_objective(cfg: Config) -> Objective:
    """The objective named by `cfg.problem`."""
    if cfg.problem == "sphere":
        return synthetic.sphere()
    if cfg.problem == "rastrigin":
        return synthetic.rastrigin()
    return walking.walking_objective(cfg)
