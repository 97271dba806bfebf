"""The simulation's types: static config, the built model, the rollout state and its metrics.

`SimConfig` (`model.simconfig`) and `Simulator` are static (hashable, closed over by jit);
`State` and `Metrics` are frozen pytrees carried by the scan and changed with `.replace`.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct

from walkopt.model import body, clutch, contact, control, ledger, timing
from walkopt.model.body import mjx
from walkopt.model.kinematics import Geometry
from walkopt.model.simconfig import SimConfig


@dataclasses.dataclass(frozen=True, eq=False)
class Simulator:
    """A built model: static config, MuJoCo models and derived constants.

    Compared and hashed by identity (its arrays are not hashable), so that compiled programs can be
    kept per simulator (`walking.batch.programs`).
    """

    cfg: SimConfig
    mj: mujoco.MjModel
    mx: mjx.Model
    geo: Geometry
    gp: contact.GroundParams
    lim: contact.JointLimits
    cc: control.ControlConstants
    q0: np.ndarray  # start qpos
    qd0: np.ndarray  # start qvel

    @property
    def bw(self) -> float:
        """Body weight (N)."""
        return self.cfg.bw

    @property
    def total_mass(self) -> float:
        """Mass of the model's bodies (kg), the cfg.mass up to rounding."""
        return float(self.mj.body_mass.sum())

    @property
    def hip_height(self) -> float:
        """Standing hip height (m)."""
        return body.standing_hip_height(self.cfg.height)


@struct.dataclass
class CyclePeak:
    """A joint angle's peak per leg [2] within a window of the gait cycle under way, and its value
    and timing summed over the counted cycles (`sim.cycle_peak`)."""

    strike: jnp.ndarray  # s, the leg's last counted heel strike (NaN before its first)
    stride: jnp.ndarray  # s, its last stride, strike to strike (NaN before its second strike)
    angle: jnp.ndarray  # rad, the largest angle since the strike within the window (-inf: none)
    time: jnp.ndarray  # s, when it came
    value_sum: jnp.ndarray  # rad, the peaks summed over the counted cycles, both legs
    pct_sum: jnp.ndarray  # % of the cycle after heel strike, their timing summed
    count: jnp.ndarray  # the counted cycles, both legs


@struct.dataclass
class Metrics:
    """Per-walker bookkeeping; frozen once the walker falls or completes its gait cycles."""

    x0: jnp.ndarray  # m, start position of the hip
    distance: jnp.ndarray  # m
    steps: jnp.ndarray  # heel strikes, alternating legs (a re-strike of the same foot is no step)
    cycles: jnp.ndarray  # right-leg steps after the start
    last_leg: jnp.ndarray  # leg of the last counted heel strike (0 = right, the start)
    work_ce: jnp.ndarray  # J, positive CE work of the six muscles
    work_ankle_pd: jnp.ndarray  # J, positive work of the swing ankle PD (not a muscle)
    work_limits: jnp.ndarray  # J, absolute work of the soft joint limits (passive structure)
    knee_stop_impulse: jnp.ndarray  # N·m·s, integral of |knee stop torque| over stance, both legs
    knee_units_impulse: jnp.ndarray  # N·m·s, the same of sum |knee unit torque| (the knee clutches)
    knee_peak: CyclePeak  # the stance knee flexion peak (first 40 % of the cycle)
    hip_swing: CyclePeak  # the swing hip flexion peak (after 60 % of the cycle)
    thigh_swing: CyclePeak  # the swing thigh's peak angle from the vertical (the same window)
    ledger: ledger.Ledger  # the energy books (model/ledger.py)
    fallen: jnp.ndarray  # bool
    done: jnp.ndarray  # bool, completed the gait cycles
    fall_time: jnp.ndarray  # s (inf if not fallen)
    finish_time: jnp.ndarray  # s (inf if not done)


@struct.dataclass
class State:
    """Everything a rollout carries: the MJX data and the model's own state."""

    data: mjx.Data
    ground: contact.ContactState  # [4] points: heel_r, toe_r, heel_l, toe_l
    gait: control.GaitState
    timing: timing.TimingState | None  # event timing memory (None without `event_timing`)
    clutch: clutch.ClutchState  # [2, 6]
    l_ce: jnp.ndarray  # [2, 3] fibre lengths of SOL, HFL, HEX (m)
    v_ce: jnp.ndarray  # [2, 3] their velocities over the last step (m/s): the next step's start
    act: jnp.ndarray  # [2, 3] activations
    delay_ap: control.Delay  # soleus fibre force, [n, 2]
    delay_hip: control.Delay  # HAT pitch, rate, thigh angles and rates, [n, 6]
    reflex: control.ReflexState | None  # the reflex hip controller's memory (None: the paper's)
    metrics: Metrics
    i: jnp.ndarray  # step counter
