"""The simulation's static settings: subject, time step, rollout length and model variants."""

from __future__ import annotations

import dataclasses

from walkopt.model.muscle import FIBRE_ITERATIONS
from walkopt.model.vocab import (
    DEFAULT_DT,
    DEFAULT_HEIGHT,
    DEFAULT_KNEE_STOP_DEG,
    DEFAULT_MASS,
    DEFAULT_STOP_STIFFNESS,
    GRAVITY,
)


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Static simulation settings (hashable)."""

    height: float = DEFAULT_HEIGHT  # m
    mass: float = DEFAULT_MASS  # kg
    dt: float = DEFAULT_DT  # s
    gait_cycles: int = 10
    time_limit: float = 20.0  # s
    hip_switch_on_hs: bool = (
        False  # hip 1 -> 2 at HS instead of MAXEXT (paper's Discussion variant)
    )
    hip_control: str = "paper"  # `params.HIP_CONTROLLERS`: the paper's PD laws or swing reflexes
    fibre_iterations: int = FIBRE_ITERATIONS  # Newton steps of the fibre's backward Euler
    event_timing: bool = False  # carry the events' timing into derivatives (`model.timing`)
    knee_stop_deg: float = DEFAULT_KNEE_STOP_DEG  # the knee's hyperextension stop, deg of flexion
    stop_stiffness_nm_per_deg: float = DEFAULT_STOP_STIFFNESS  # every joint stop's, N*m/deg

    @property
    def n_steps(self) -> int:
        """Number of steps of a full rollout."""
        return round(self.time_limit / self.dt)

    @property
    def bw(self) -> float:
        """Body weight (N)."""
        return self.mass * GRAVITY
