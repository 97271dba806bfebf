"""Test problems with a known minimum: the optimizer stack checked without the walking simulator.

Sphere and Rastrigin have their minimum 0 at `center` in the normalized box.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from walkopt.opt.objective import SOLVED_COST, Objective


def _test_problem(name: str, cost: Callable[[jax.Array], jax.Array], dim: int, center: float):
    """Objective for a cost over the box with minimum 0 at `center`; starts at the box middle."""
    x0 = np.full(dim, 0.5, dtype=np.float32)

    @jax.jit
    def evaluate(x: jax.Array) -> dict[str, jax.Array]:
        c = jax.vmap(cost)(x)
        return {"cost": c, "walked": c < SOLVED_COST}

    def describe(x: np.ndarray) -> dict:
        x = np.asarray(x, dtype=np.float32)
        return {
            "cost": float(cost(jnp.asarray(x))),
            "distance_to_center": float(np.linalg.norm(x - center)),
        }

    def trace(x: np.ndarray) -> dict[str, np.ndarray]:
        """Cost along the straight segment from x0 (s = 0) to x (s = 1)."""
        s = np.linspace(0.0, 1.0, 101, dtype=np.float32)
        points = x0[None, :] + s[:, None] * (np.asarray(x, dtype=np.float32) - x0)[None, :]
        return {"s": s, "x": points, "cost": np.asarray(evaluate(jnp.asarray(points))["cost"])}

    return Objective(name, dim, x0, evaluate, jax.jit(cost), describe, trace)


def sphere(dim: int = 19, center: float = 0.3) -> Objective:
    """Sphere: cost = sum_i (x_i - center)^2."""
    return _test_problem("sphere", lambda x: jnp.sum((x - center) ** 2), dim, center)


RASTRIGIN_SCALE = 10.24
"""Box units -> Rastrigin units: the box width maps to the usual domain width (2 x 5.12)."""


def rastrigin(dim: int = 19, center: float = 0.3) -> Objective:
    """Rastrigin: cost = 10 n + sum_i (u_i^2 - 10 cos(2 pi u_i)), u = 10.24 (x - center)."""

    def cost(x: jax.Array) -> jax.Array:
        u = RASTRIGIN_SCALE * (x - center)
        return 10.0 * x.shape[-1] + jnp.sum(u**2 - 10.0 * jnp.cos(2.0 * math.pi * u))

    return _test_problem("rastrigin", cost, dim, center)
