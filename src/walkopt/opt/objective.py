"""What the optimizers minimize: the `Objective` interface.

An objective works in the normalized box [0, 1]^dim. `evaluate` scores a whole population in one
call; `smooth_cost` is the differentiable scalar the gradient stage follows. A non-finite cost is
data, not an error: `sanitize` turns it into `FALL_COST` for both optimizers.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

FALL_COST = 1.0e3
"""Cost of a failed evaluation (fall, NaN/Inf); larger than any walking cost of transport."""

SOLVED_COST = 1.0e-3
"""A test-problem candidate with a cost below this counts as "walked" (solved)."""


@dataclasses.dataclass(frozen=True)
class Objective:
    """A minimization problem over the normalized box [0, 1]^dim."""

    name: str
    dim: int
    x0: np.ndarray
    evaluate: Callable[[jax.Array], dict[str, jax.Array]]
    smooth_cost: Callable[[jax.Array], jax.Array]
    describe: Callable[..., dict] | None = None  # (x) -> its metrics; walking: (x, traced=True)
    trace: Callable[[np.ndarray], dict[str, np.ndarray]] | None = None
    check: Callable[[np.ndarray], dict] | None = None  # a walker's time-step convergence


def sanitize(cost: jax.Array) -> jax.Array:
    """Non-finite costs -> FALL_COST; finite costs are capped at FALL_COST."""
    return jnp.where(jnp.isfinite(cost), jnp.minimum(cost, FALL_COST), FALL_COST)
