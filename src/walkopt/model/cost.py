"""The cost of a rollout (Endo & Herr eq. 6-8), optionally with a walking-speed band.

    cost = 10 / (D + N)        if the walker falls (or has not completed the gait cycles in time)
         = c_mt = W+ / (M D)   otherwise, with M the body weight (N),
D the distance walked (m), N the number of steps, W+ the positive CE work of the three muscles of
both legs (J). D and W+ cover exactly the required gait cycles (the metrics freeze at the last heel
strike), so walking on does not change the cost and standing still never scores well.

The paper leaves the walking speed free. With a `SpeedBand` [v_lo, v_hi] a walker pays
w * (max(v_lo - v, 0) + max(v - v_hi, 0)) on top of c_mt, v = D / T its mean speed over the gait
cycles (T their duration): economy at a chosen speed, as a designer asks for it.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp

from walkopt.model.state import Metrics
from walkopt.model.vocab import GRAVITY as G

MIN_PROGRESS = 0.1  # m + steps, floor of D + N so a walker that falls at once has a finite cost


def cost_of_transport(work: jnp.ndarray, mass: float, distance: jnp.ndarray) -> jnp.ndarray:
    """Paper eq. 8: c_mt = W+ / (m g D), dimensionless."""
    return work / (mass * G * jnp.maximum(distance, 1e-3))


def fall_cost(distance: jnp.ndarray, steps: jnp.ndarray) -> jnp.ndarray:
    """Paper eq. 6, first branch: 10 / (D + N)."""
    return 10.0 / jnp.maximum(jnp.maximum(distance, 0.0) + steps, MIN_PROGRESS)


@dataclasses.dataclass(frozen=True)
class SpeedBand:
    """Mean walking speeds (m/s) the cost accepts as they are; outside, `weight` per m/s is added."""

    low: float
    high: float
    weight: float = 1.0


def mean_speed(m: Metrics) -> jnp.ndarray:
    """D / T over the completed gait cycles (m/s); 0 for a walker that has not completed them."""
    return jnp.where(m.done, m.distance / jnp.where(m.done, m.finish_time, 1.0), 0.0)


def speed_penalty(speed: jnp.ndarray, band: SpeedBand) -> jnp.ndarray:
    """w * (max(v_lo - v, 0) + max(v - v_hi, 0)), dimensionless like c_mt."""
    return band.weight * (jnp.maximum(band.low - speed, 0.0) + jnp.maximum(speed - band.high, 0.0))


def cost(m: Metrics, mass: float, band: SpeedBand | None = None) -> jnp.ndarray:
    """Paper eq. 6: c_mt (+ the speed band's penalty) for a walker that completed the gait cycles,
    else 10 / (D + N)."""
    walked = cost_of_transport(m.work_ce, mass, m.distance)
    if band is not None:
        walked = walked + speed_penalty(mean_speed(m), band)
    return jnp.where(m.done, walked, fall_cost(m.distance, m.steps))
