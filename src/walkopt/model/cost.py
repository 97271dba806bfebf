"""The cost of a rollout (Endo & Herr eq. 6-8), optionally with bands on gait measures.

    cost = 10 / (D + N)        if the walker falls (or has not completed the gait cycles in time)
         = c_mt = W+ / (M D)   otherwise, with M the body weight (N),
D the distance walked (m), N the number of steps, W+ the positive CE work of the three muscles of
both legs (J). D and W+ cover exactly the required gait cycles (the metrics freeze at the last heel
strike), so walking on does not change the cost and standing still never scores well.

The paper leaves the walking speed and the step length free. With a `Band` [lo, hi] on a gait
measure x a walker pays w * (max(lo - x, 0) + max(x - hi, 0)) on top of c_mt (`Bands`): the mean
speed v = D / T over the gait cycles (T their duration; w per m/s) and the mean step length D / N
(w per m): economy at a chosen speed and step length (so cadence), as a designer or a treadmill
protocol asks for it. A third band on the knee stop's share S / (S + U) of the stance knee's
absolute moment impulse (S the stop's, U the five knee units'; w per unit of share) asks for a
knee carried by its clutch units (Endo & Herr's hypothesis) instead of by its hyperextension stop.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp

from walkopt.model.state import CyclePeak, Metrics
from walkopt.model.vocab import GRAVITY as G

MIN_PROGRESS = 0.1  # m + steps, floor of D + N so a walker that falls at once has a finite cost


def cost_of_transport(work: jnp.ndarray, mass: float, distance: jnp.ndarray) -> jnp.ndarray:
    """Paper eq. 8: c_mt = W+ / (m g D), dimensionless."""
    return work / (mass * G * jnp.maximum(distance, 1e-3))


def fall_cost(distance: jnp.ndarray, steps: jnp.ndarray) -> jnp.ndarray:
    """Paper eq. 6, first branch: 10 / (D + N)."""
    return 10.0 / jnp.maximum(jnp.maximum(distance, 0.0) + steps, MIN_PROGRESS)


@dataclasses.dataclass(frozen=True)
class Band:
    """Values of a gait measure the cost accepts as they are; outside, `weight` per unit is added."""

    low: float
    high: float
    weight: float = 1.0


@dataclasses.dataclass(frozen=True)
class Bands:
    """The cost's optional bands: mean walking speed (m/s), mean step length (m) and the knee
    stop's share of the stance knee moment (dimensionless)."""

    speed: Band | None = None
    step: Band | None = None
    knee_stop: Band | None = None


NO_BANDS = Bands()  # the paper's cost


def mean_speed(m: Metrics) -> jnp.ndarray:
    """D / T over the completed gait cycles (m/s); 0 for a walker that has not completed them."""
    return jnp.where(m.done, m.distance / jnp.where(m.done, m.finish_time, 1.0), 0.0)


def mean_step_length(m: Metrics) -> jnp.ndarray:
    """D / N over the completed gait cycles (m); 0 for a walker that has not completed them."""
    return jnp.where(m.done, m.distance / jnp.maximum(m.steps, 1), 0.0)


def knee_stop_share(m: Metrics) -> jnp.ndarray:
    """S / (S + U), the stop's share of the stance knee's absolute moment impulse over the rollout
    (both legs; S the stop's, U the five knee units'); 0 where both are 0."""
    total = m.knee_stop_impulse + m.knee_units_impulse
    return jnp.where(total > 0.0, m.knee_stop_impulse / jnp.where(total > 0.0, total, 1.0), 0.0)


def knee_peak_pct(m: Metrics) -> jnp.ndarray:
    """The stance knee flexion peak's mean time after heel strike, % of the gait cycle, over the
    counted cycles of both legs (`sim.cycle_peak`); 0 without one."""
    k = m.knee_peak
    return jnp.where(k.count > 0, k.pct_sum / jnp.maximum(k.count, 1), 0.0)


def knee_peak_deg(m: Metrics) -> jnp.ndarray:
    """The stance knee flexion peak's mean (deg), over the counted cycles of both legs; 0 without
    one. Its timing (`knee_peak_pct`) is that of a flexion only where this is well above the
    hyperextension stop's angle: a knee resting on its stop peaks anywhere in the window."""
    return _mean_peak_deg(m.knee_peak)


def hip_swing_peak_deg(m: Metrics) -> jnp.ndarray:
    """The swing hip flexion peak's mean (deg, Winter's signs) over the counted cycles of both
    legs; 0 without one."""
    return _mean_peak_deg(m.hip_swing)


def thigh_swing_peak_deg(m: Metrics) -> jnp.ndarray:
    """The swing thigh's peak angle from the vertical (deg, forward +: the hip's flexion less the
    HAT's pitch), the same mean; 0 without one."""
    return _mean_peak_deg(m.thigh_swing)


def _mean_peak_deg(k: CyclePeak) -> jnp.ndarray:
    """A cycle peak's mean value (deg) over its counted cycles (`sim.cycle_peak`); 0 without one."""
    return jnp.where(k.count > 0, jnp.degrees(k.value_sum) / jnp.maximum(k.count, 1), 0.0)


def band_penalty(value: jnp.ndarray, band: Band) -> jnp.ndarray:
    """w * (max(lo - x, 0) + max(x - hi, 0)), dimensionless like c_mt."""
    return band.weight * (jnp.maximum(band.low - value, 0.0) + jnp.maximum(value - band.high, 0.0))


def cost(m: Metrics, mass: float, bands: Bands = NO_BANDS) -> jnp.ndarray:
    """Paper eq. 6: c_mt (+ the bands' penalties) for a walker that completed the gait cycles,
    else 10 / (D + N)."""
    walked = cost_of_transport(m.work_ce, mass, m.distance)
    measures = (
        (mean_speed, bands.speed),
        (mean_step_length, bands.step),
        (knee_stop_share, bands.knee_stop),
    )
    for measure, band in measures:
        if band is not None:
            walked = walked + band_penalty(measure(m), band)
    return jnp.where(m.done, walked, fall_cost(m.distance, m.steps))
