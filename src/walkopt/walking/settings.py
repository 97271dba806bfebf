"""A validated config's walking settings: simulator settings, the cost's bands, the start point."""

from __future__ import annotations

import numpy as np

from walkopt.config import Config
from walkopt.model import cost as cost_mod
from walkopt.model import params
from walkopt.model.state import SimConfig


def sim_config(cfg: Config) -> SimConfig:
    """The simulator settings of a validated config."""
    return SimConfig(
        height=float(cfg.subject.height_m),
        mass=float(cfg.subject.mass_kg),
        dt=float(cfg.simulation.timestep_s),
        gait_cycles=int(cfg.simulation.gait_cycles),
        time_limit=float(cfg.simulation.time_limit_s),
        hip_switch_on_hs=cfg.simulation.hip_switch_event == "heel_strike",
        hip_control=cfg.control.hip,
        knee_stop_deg=float(cfg.simulation.knee_stop_deg),
        stop_stiffness_nm_per_deg=float(cfg.simulation.stop_stiffness_nm_per_deg),
    )


def space(cfg: Config) -> params.Space:
    """The parameter space of a validated config's hip controller."""
    return params.space(cfg.control.hip)


def bands(cfg: Config) -> cost_mod.Bands:
    """The cost's speed, step-length and knee-stop bands of a validated config (none: the paper's
    cost)."""
    c = cfg.cost

    def band(span: tuple[float, float] | None, weight: float) -> cost_mod.Band | None:
        return (
            None if span is None else cost_mod.Band(float(span[0]), float(span[1]), float(weight))
        )

    return cost_mod.Bands(
        speed=band(c.speed_range_m_s, c.speed_weight),
        step=band(c.step_length_range_m, c.step_length_weight),
        knee_stop=band(c.knee_stop_share_range, c.knee_stop_share_weight),
    )


def start_point(cfg: Config) -> np.ndarray:
    """The physical parameters `ga.start` names: a named set or a parameter file."""
    name, sp = cfg.ga.start, space(cfg)
    named = {"literature": sp.literature, "default": sp.defaults}
    return named[name]() if name in named else params.load_json(name, sp)
