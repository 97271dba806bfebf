"""The `Objective` interface: a minimization problem over the normalized box [0, 1]^dim.

Defined below both the problems that fill it (`walkopt.walking`, the test problems of
`opt.synthetic`) and the optimizers that take it (`walkopt.opt`, which see a problem only through
the objective passed to them). `evaluate` scores a whole population in one call; `smooth_cost` is
the differentiable scalar the gradient stage follows.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import jax
import numpy as np

# per-candidate metrics an `evaluate` may add to its `cost` and `walked`: what scoring the candidate
# took (its rollouts, and the seconds they simulated), not what it found
COUNTS = ("rollouts", "simulated_s")


def counts(metrics: dict) -> dict[str, float]:
    """The population's totals of the `COUNTS` its metrics report."""
    return {k: float(np.sum(np.asarray(metrics[k]))) for k in COUNTS if k in metrics}


@dataclasses.dataclass(frozen=True)
class Objective:
    """A minimization problem over the normalized box [0, 1]^dim."""

    name: str
    dim: int
    x0: np.ndarray
    evaluate: Callable[[jax.Array], dict[str, jax.Array]]  # x [P, dim] -> cost, walked, ...
    smooth_cost: Callable[[jax.Array], jax.Array]
    describe: Callable[..., dict] | None = None  # (x) -> its metrics; walking: (x, traced=True)
    trace: Callable[[np.ndarray], dict[str, np.ndarray]] | None = None
    check: Callable[[np.ndarray], dict] | None = None  # a walker's gait at half the time step
    save: Callable[[Path, np.ndarray], None] | None = None  # (path, x): the result's parameter file
    parameters: Callable[[np.ndarray], dict] | None = None  # x [dim] or [P, dim], named
