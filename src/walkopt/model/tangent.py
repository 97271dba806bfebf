"""Derivatives without values: `crossing`, the timing carrier of a threshold crossing, and
`with_tangent`, a value that takes another expression's derivative on top of its own.

Together they let `model.timing` give `jax.grad` the effect of *when* a gait event happens without
touching the rollout: `with_tangent(x, dx)` is x in value, bit for bit (dx's value is not used, so
XLA drops its computation from a rollout that is not differentiated), and x's derivative plus
dx's under `jax.jvp` / `jax.grad`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import Array


@jax.custom_jvp
def with_tangent(x: Array, dx: Array) -> Array:
    """x, whose derivative is x's plus dx's (dx's value is ignored)."""
    return x


@with_tangent.defjvp
def _with_tangent_jvp(primals: tuple[Array, Array], tangents: tuple[Array, Array]):
    x, _ = primals
    x_dot, dx_dot = tangents
    return x, x_dot + dx_dot


def crossing(s: Array, s_prev: Array) -> Array:
    """Carrier of an upward crossing of 0 between samples s_prev < 0 <= s: value 0, derivative
    ds / (s - s_prev), that of the fraction of the step by which the linearly interpolated
    crossing precedes the sample s. Zero (no derivative) where the signal did not rise."""
    rise = s - s_prev
    up = rise > 0.0
    return jnp.where(
        up, (s - jax.lax.stop_gradient(s)) / jax.lax.stop_gradient(jnp.where(up, rise, 1.0)), 0.0
    )
