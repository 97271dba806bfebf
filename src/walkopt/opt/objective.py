"""What the optimizers minimize: the `Objective` interface (`walkopt.objective`), and its costs.

An objective works in the normalized box [0, 1]^dim. `evaluate` scores a whole population in one
call; `smooth_cost` is the differentiable scalar the gradient stage follows. A non-finite cost is
data, not an error: `sanitize` turns it into `FALL_COST` for both optimizers.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from walkopt.objective import COUNTS, Objective, counts

__all__ = ["COUNTS", "FALL_COST", "SOLVED_COST", "Objective", "counts", "sanitize"]

FALL_COST = 1.0e3
"""Cost of a failed evaluation (fall, NaN/Inf); larger than any walking cost of transport."""

SOLVED_COST = 1.0e-3
"""A test-problem candidate with a cost below this counts as "walked" (solved)."""


def sanitize(cost: jax.Array) -> jax.Array:
    """Non-finite costs -> FALL_COST; finite costs are capped at FALL_COST."""
    return jnp.where(jnp.isfinite(cost), jnp.minimum(cost, FALL_COST), FALL_COST)
