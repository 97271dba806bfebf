"""The named metrics of a rollout's final state, and its energy ledger as a table."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from walkopt import files
from walkopt.model import cost as cost_mod
from walkopt.model import ledger
from walkopt.model.state import Simulator, State
from walkopt.model.vocab import CLUTCHES, MUSCLES

ENERGY = "energy/"  # prefix of the ledger's metrics


def metrics(
    s: Simulator, st: State, bands: cost_mod.Bands = cost_mod.NO_BANDS
) -> dict[str, jnp.ndarray]:
    """Named metrics of a (batch of) final state(s); the cost with the bands, if any."""
    m = st.metrics
    t = st.data.time
    return {
        "cost": cost_mod.cost(m, s.cfg.mass, bands),
        "walked": m.done,
        "fell": m.fallen,
        "distance_m": m.distance,
        "steps": m.steps,
        "gait_cycles": m.cycles,
        "fall_time_s": jnp.where(m.fallen, m.fall_time, jnp.nan),
        "sim_time_s": jnp.where(m.done, m.finish_time, t),
        "mean_speed_m_s": jnp.where(m.done, cost_mod.mean_speed(m), jnp.nan),
        "positive_work_J": m.work_ce,
        "cost_of_transport": cost_mod.cost_of_transport(m.work_ce, s.cfg.mass, m.distance),
        "ankle_pd_work_J": m.work_ankle_pd,
        "joint_limit_work_J": m.work_limits,
        "knee_stop_impulse_Nms": m.knee_stop_impulse,
        "knee_units_impulse_Nms": m.knee_units_impulse,
        "knee_stop_share": cost_mod.knee_stop_share(m),
        "knee_peak_pct": cost_mod.knee_peak_pct(m),
        "knee_peak_deg": cost_mod.knee_peak_deg(m),
        "hip_swing_peak_deg": cost_mod.hip_swing_peak_deg(m),
        "thigh_swing_peak_deg": cost_mod.thigh_swing_peak_deg(m),
        **{f"{ENERGY}{k}": v for k, v in ledger.summary(m.ledger).items()},
    }


def energy_table(flat: dict) -> dict:
    """The `energy/...` metrics of one walker as a nested table: per-unit arrays by unit name."""
    out = {}
    for key, value in flat.items():
        if key.startswith(ENERGY):
            v = np.asarray(value)
            names = {3: MUSCLES, 6: CLUTCHES}.get(v.size)
            out[key[len(ENERGY) :]] = (
                {n: float(x) for n, x in zip(names, v, strict=True)} if v.ndim else float(v)
            )
    return files.jsonable(out)
